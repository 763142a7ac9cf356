"""Labelled datasets the core's training and measuring need: PCD files (:mod:`pbd.data.pcd`), the mOSD
layout and categories (:mod:`pbd.data.mosd`), segmentation scores (:mod:`pbd.data.segmetrics`)."""
