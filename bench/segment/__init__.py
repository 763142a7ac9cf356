"""``pbd bench segment``: segmenters scored on labelled RGB-D scenes (mOSD or rendered)."""
