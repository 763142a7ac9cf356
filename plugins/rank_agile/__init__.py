"""The ``agile`` ranker: the paper's AGILE baseline (grasp images, HOG features, a degree-2 polynomial SVM).

Being written; until its model lands this module registers nothing.
"""
