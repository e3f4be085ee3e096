"""Tracking metrics (CLEAR-MOT, HOTA, identity) and benchmark protocols (KITTI 2D, AB3DMOT's
KITTI 3D, JRDB 3D, per-distance breakdown). See docs/evaluation.md.

numpy/scipy only; the file readers come from ``datamodules.kitti`` / ``datamodules.jrdb``.
"""

from tracking.evaluation.sequence import EvaluationInputError, SequenceData
from tracking.evaluation.summary import evaluate_sequences

__all__ = ["EvaluationInputError", "SequenceData", "evaluate_sequences"]
