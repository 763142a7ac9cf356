"""``pbd bench run``: a program run on many seeds, with success rate and step timings."""
