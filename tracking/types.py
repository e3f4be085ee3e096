"""Types at the tracker's boundary: per-frame detections in, the frame's tracks out.

All boxes follow ``tracking.geometry``: 3D boxes ``(N, 7) float64 [x, y, z, l, w, h, yaw]`` in the
z-up ground frame (KITTI: rectified camera 0 rotated to z-up; JRDB: the base frame), metres and
radians; 2D boxes ``(N, 4) float64 [x1, y1, x2, y2]`` pixels of the tracker's camera model.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tracking.geometry.transforms import FloatArray


class TrackerInputError(ValueError):
    """A frame the tracker cannot use (bad shape, non-finite value, wrong feature length, order)."""


def _empty(cols: int) -> FloatArray:
    return np.zeros((0, cols), dtype=np.float64)


@dataclass
class Detections3D:
    """N detections with a 3D box (LiDAR / F-PointNet), optionally with their own 2D box.

    boxes: (N, 7) float64 [x, y, z, l, w, h, yaw], ground frame.
    scores: (N,) float64 detector confidence (any scale; higher is better).
    boxes2d: (N, 4) float64 [x1, y1, x2, y2] image box of the same object, NaN rows where the
        detection has none (then only the 3D update runs for it). None: no 2D boxes at all.
    features: (N, F) float32/float64 appearance embedding (fused 2D+3D), or None.
    features2d: (N, F2) the 2D (re-id) embedding of the same boxes, or None: it keeps the tracks'
        2D appearance current for the 2D-only round.
    points: (N,) int64 LiDAR points inside each 3D box (the detection block counts them), or
        None: unknown (``lifecycle.min_box_points`` then keeps every row).
    top_z: (N,) float64 ground-frame z (m) of the highest LiDAR point in each 3D box's column
        (``tracking.geometry.boxes.box_top_z``; the detection block measures it), NaN where the
        column is empty, or None: unknown (``ground.z_m`` then leaves the boxes as they are).
    centroid: (N, 2) float64 ground-frame mean [x, y] (m) of the LiDAR points inside each 3D box
        (``tracking.geometry.boxes.box_centroid_xy``), NaN rows where the box holds none, or
        None: unknown (``centroid.radial_offset_m`` then leaves the boxes as they are).
    """

    boxes: FloatArray = field(default_factory=lambda: _empty(7))
    scores: FloatArray = field(default_factory=lambda: np.zeros(0))
    boxes2d: FloatArray | None = None
    features: np.ndarray | None = None
    features2d: np.ndarray | None = None
    points: np.ndarray | None = None
    top_z: np.ndarray | None = None
    centroid: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.boxes)

    def select(self, keep: np.ndarray) -> Detections3D:
        return Detections3D(
            self.boxes[keep],
            self.scores[keep],
            None if self.boxes2d is None else self.boxes2d[keep],
            None if self.features is None else self.features[keep],
            None if self.features2d is None else self.features2d[keep],
            None if self.points is None else self.points[keep],
            None if self.top_z is None else self.top_z[keep],
            None if self.centroid is None else self.centroid[keep],
        )


@dataclass
class Detections2D:
    """M image-only detections (a 2D box without a usable 3D box).

    boxes: (M, 4) float64 [x1, y1, x2, y2] pixels; scores: (M,) float64;
    features: (M, F2) 2D appearance embedding or None.
    """

    boxes: FloatArray = field(default_factory=lambda: _empty(4))
    scores: FloatArray = field(default_factory=lambda: np.zeros(0))
    features: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.boxes)

    def select(self, keep: np.ndarray) -> Detections2D:
        return Detections2D(
            self.boxes[keep],
            self.scores[keep],
            None if self.features is None else self.features[keep],
        )


@dataclass
class FrameInput:
    """One frame for ``Tracker.step``: its index (strictly increasing) and its detections.

    timestamp: seconds (sensor clock; any origin), strictly increasing over a sequence, or None:
    the tracker then times the frame by ``kalman.frame_period_s`` x the frame index difference.
    """

    frame: int
    dets3d: Detections3D = field(default_factory=Detections3D)
    dets2d: Detections2D = field(default_factory=Detections2D)
    timestamp: float | None = None


@dataclass
class TrackSet:
    """K tracks output for one frame (already filtered by the output rule).

    ids: (K,) int64 track ids, unique within one tracker instance.
    boxes: (K, 7) float64 filtered 3D box, ground frame. velocities: (K, 2) float64 m/s (vx, vy).
    boxes2d: (K, 4) float64 image box (see ``OutputConfig.box2d``), NaN where not projectable.
    scores: (K,) float64 track score (mean detection score over its hits).
    confirmed: (K,) bool; hits: (K,) int64 matched frames so far; updated: (K,) bool, matched
    to a detection in this frame.
    """

    frame: int
    ids: np.ndarray
    boxes: FloatArray
    velocities: FloatArray
    boxes2d: FloatArray
    scores: FloatArray
    confirmed: np.ndarray
    hits: np.ndarray
    updated: np.ndarray

    def __len__(self) -> int:
        return len(self.ids)
