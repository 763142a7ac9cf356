"""The paper's grasp experiment (``pbd bench grasp``) and the AGILE ranker's training labels
(``pbd ranker label``): one trial rig (:mod:`bench.grasp.trial`) shared by both."""
