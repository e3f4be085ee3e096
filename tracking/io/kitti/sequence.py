"""One KITTI tracking sequence for one class, ready to track: calibration, camera, public
detections and (when present) labels, served frame by frame.

Boxes leave this module in the project's conventions: 3D ``(N, 7) [x, y, z, l, w, h, yaw]`` in
the KITTI ground frame, 2D ``(N, 4) [x1, y1, x2, y2]`` pixels of camera 2.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tracking.geometry.projection import PinholeCamera
from tracking.geometry.transforms import FloatArray
from tracking.io.images import png_size
from tracking.io.kitti.calib import KittiCalib, read_kitti_calib
from tracking.io.kitti.detections import (
    Detections2DTable,
    Detections3DTable,
    read_pointrcnn_detections,
    read_rrc_detections,
)
from tracking.io.kitti.labels import KittiObjects, read_tracking_file
from tracking.io.kitti.layout import KittiTrackingLayout

log = logging.getLogger(__name__)

# KITTI tracking images are 1242x375 for most sequences (1224-1241 x 370-376 for a few); used
# only when the sequence's first image is not on disk to read the real size from.
DEFAULT_IMAGE_SIZE = (1242, 375)


@dataclass(frozen=True)
class KittiDetectionFrame:
    """The detections of one frame.

    boxes2d: (N2, 4) 2D detections (RRC); scores2d: (N2,)
    boxes3d: (N3, 7) 3D detections (PointRCNN), ground frame; boxes3d_image: (N3, 4) their
    projected 2D boxes as given in the file; scores3d: (N3,)
    """

    frame: int
    boxes2d: FloatArray
    scores2d: FloatArray
    boxes3d: FloatArray
    boxes3d_image: FloatArray
    scores3d: FloatArray


@dataclass(frozen=True)
class KittiSequence:
    """name: "0000"; n_frames: frames 0..n_frames-1; camera: camera 2 taking ground-frame points;
    labels: the label file's rows of all classes (None when the split has no labels)."""

    name: str
    cls: str
    n_frames: int
    calib: KittiCalib
    camera: PinholeCamera
    detections2d: Detections2DTable
    detections3d: Detections3DTable
    labels: KittiObjects | None

    def frames(self) -> Iterator[KittiDetectionFrame]:
        """Every frame 0..n_frames-1 in order, with empty arrays where a frame has no detections."""
        d2 = self.detections2d.by_frame()
        d3 = self.detections3d.by_frame()
        empty4, empty = np.zeros((0, 4)), np.zeros(0)
        for f in range(self.n_frames):
            a, b = d2.get(f), d3.get(f)
            yield KittiDetectionFrame(
                frame=f,
                boxes2d=a.boxes if a else empty4,
                scores2d=a.score if a else empty,
                boxes3d=b.boxes3d() if b else np.zeros((0, 7)),
                boxes3d_image=b.boxes2d if b else empty4,
                scores3d=b.score if b else empty,
            )


def _last_frame(*frames: NDArray[np.int64]) -> int:
    return max((int(f.max()) for f in frames if len(f)), default=-1)


def load_kitti_sequence(
    layout: KittiTrackingLayout,
    seq: str,
    cls: str,
    *,
    split: str = "train",
    detections_2d: str = "rrc",
    detections_3d: str = "pointrcnn",
) -> KittiSequence:
    """Load sequence ``seq`` for class ``cls`` ("Car" / "Pedestrian").

    The frame count comes from the split's seqmap when it lists ``seq``, else from the last
    frame seen in labels and detections. A detection frame beyond the seqmap is an error.
    """
    calib = read_kitti_calib(layout.calib(seq))
    d2 = read_rrc_detections(layout.detections_2d(cls, seq, detections_2d))
    d3 = read_pointrcnn_detections(layout.detections_3d(cls, seq, detections_3d))
    labels = read_tracking_file(layout.labels(seq)) if layout.labels(seq).is_file() else None
    seen = _last_frame(
        d2.frame, d3.frame, labels.frame if labels is not None else np.zeros(0, np.int64)
    )
    n_frames = seen + 1
    if layout.seqmap(split).is_file():
        entry = {e.name: e for e in layout.sequences(split)}.get(seq)
        if entry is not None:
            if seen >= entry.n_frames:
                raise ValueError(
                    f"sequence {seq}: frame {seen} in its files lies past the seqmap's "
                    f"{entry.n_frames} frames ({layout.seqmap(split)})"
                )
            n_frames = entry.n_frames
    image = layout.image(seq, 0)
    if image.is_file():
        width, height = png_size(image)
    else:
        width, height = DEFAULT_IMAGE_SIZE
        log.info("%s: no image at %s, assuming %dx%d", seq, image, width, height)
    return KittiSequence(
        name=seq,
        cls=cls,
        n_frames=n_frames,
        calib=calib,
        camera=calib.camera(2, width=width, height=height),
        detections2d=d2,
        detections3d=d3,
        labels=labels,
    )
