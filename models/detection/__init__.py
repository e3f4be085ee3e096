"""2D person detectors for the JRDB panorama and KITTI images.

``build_detector(**config)`` builds (and rebuilds, from an exported config) a detector:
``family: yolo`` (``models.detection.yolo.build_yolo``) or ``family: rcnn``
(``models.detection.rcnn.build_rcnn``). Every detector takes a list of ``(3, H, W)`` float RGB
images in [0, 1] and returns per-image ``{"boxes", "scores", "labels"}`` in eval mode (losses in
training mode, given targets). ``predict`` / ``predict_panorama`` wrap that for the tracker.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from models.detection.predict import (
    PERSON_LABEL_KEY,
    Detections2DArrays,
    predict,
    predict_panorama,
    tiling_from_normalisation,
)
from models.detection.tiling import TilingConfig

if TYPE_CHECKING:
    from models.detection.rcnn import RCNNDetector
    from models.detection.yolo import YoloDetector


def build_detector(family: str = "yolo", **config: Any) -> YoloDetector | RCNNDetector:
    """A detector from its config; the ``person_label`` attribute names the person class id."""
    person_label = config.pop(PERSON_LABEL_KEY, None)
    model: YoloDetector | RCNNDetector
    if family == "yolo":
        from models.detection.yolo import build_yolo

        model = build_yolo(**config)
        keep = config.get("keep_classes")
        default_label = int(keep[0]) if keep else 0
    elif family == "rcnn":
        from models.detection.rcnn import build_rcnn

        model = build_rcnn(**config)
        default_label = 1  # torchvision: 0 is the background, COCO person is 1
    else:
        raise ValueError(f"unknown detector family {family!r} (expected 'yolo' or 'rcnn')")
    model.person_label = int(person_label) if person_label is not None else default_label
    return model


__all__ = [
    "Detections2DArrays",
    "TilingConfig",
    "build_detector",
    "predict",
    "predict_panorama",
    "tiling_from_normalisation",
]
