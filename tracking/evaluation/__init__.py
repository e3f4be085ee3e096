"""Tracking metrics (CLEAR-MOT, HOTA, identity) and benchmark protocols (KITTI 2D as TrackEval,
AB3DMOT's KITTI 3D, JRDB 3D, per-distance breakdown). See docs/evaluation.md.

numpy/scipy only; the file readers come from ``tracking.io.kitti`` / ``tracking.io.jrdb``.
"""

from tracking.evaluation.benchmark import evaluate_kitti
from tracking.evaluation.distance import distance_breakdown, plot_distance_breakdown
from tracking.evaluation.jrdb import JrdbRules, evaluate_jrdb, evaluate_jrdb_tracks, jrdb_sequence
from tracking.evaluation.kitti import ResultFileError
from tracking.evaluation.sequence import EvaluationInputError, SequenceData
from tracking.evaluation.summary import evaluate_sequences

__all__ = [
    "EvaluationInputError",
    "JrdbRules",
    "ResultFileError",
    "SequenceData",
    "distance_breakdown",
    "evaluate_jrdb",
    "evaluate_jrdb_tracks",
    "evaluate_kitti",
    "evaluate_sequences",
    "jrdb_sequence",
    "plot_distance_breakdown",
]
