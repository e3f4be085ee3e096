"""Inference-time tracker and the geometry every layer shares (numpy/scipy only).

Nothing in this package imports Lightning or Hydra; torch is used only to run exported models.

The Python API of the tracker (README "Python API")::

    from tracking import Tracker, load_preset
    tracker = Tracker(load_preset("kitti"))            # or a box model for the 2D update
    tracks = tracker.step(FrameInput(0, Detections3D(boxes, scores)))   # -> TrackSet
"""

from tracking.config import TrackerConfig, load_preset
from tracking.tracker import Tracker
from tracking.types import Detections2D, Detections3D, FrameInput, TrackerInputError, TrackSet

__all__ = [
    "Detections2D",
    "Detections3D",
    "FrameInput",
    "TrackSet",
    "Tracker",
    "TrackerConfig",
    "TrackerInputError",
    "load_preset",
]
