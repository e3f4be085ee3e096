"""JRMOT's detection block for one frame: 2D detector -> crops -> re-id -> F-PointNet -> fusion.

Every stage runs once per frame on all its detections (batched), and is timed. The output splits
into detections with a 3D box (enough LiDAR points in the frustum) and 2D-only detections, which
is what the tracker's two association rounds take.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, cast

import numpy as np
from numpy.typing import NDArray

from tracking.costs import unit_rows
from tracking.geometry.boxes import box_point_stats
from tracking.geometry.projection import CylindricalCamera
from tracking.geometry.transforms import FloatArray
from tracking.pipeline.crops import crop_panorama
from tracking.pipeline.stages import (
    AppearanceEncoder,
    BoxEstimator3D,
    Detector2D,
    FeatureFusion,
    FrameDetector2D,
    StageTimer,
)

# which feature 3D detections carry into the tracker (see ``DetectionBlock.appearance``)
Appearance = Literal["fused", "reid", "f3d"]
APPEARANCES: tuple[Appearance, ...] = ("fused", "reid", "f3d")


class PipelineError(ValueError):
    """A stage returned something of the wrong shape or with non-finite values (names stage, frame)."""


@dataclass
class FrameDetections:
    """The detection block's output for one frame (N detections, base frame / panorama pixels).

    boxes2d: (N, 4) float64 xyxy. scores: (N,) float64. f2d: (N, D2) float32 re-id features.
    has3d: (N,) bool, a 3D box was estimated. boxes3d: (N, 7) float64 [x, y, z, l, w, h, yaw],
    NaN rows where ``has3d`` is False. f3d: (N, D3) float32 (zeros where not has3d).
    features: (N, D) float32 the appearance the tracker uses for 3D detections (fused by default).
    box_points: (N,) int64 LiDAR points (both scans, base frame) inside each 3D box, 0 where not
        has3d; None where unknown (detections saved before 2026-12-24).
    box_top_z: (N,) float64 base-frame z of the highest LiDAR point in each 3D box's column
        (``tracking.geometry.boxes.box_top_z``; what ``ground.z_m`` reads), NaN where not has3d
        or the column is empty; None where unknown (detections saved before stop 23, 2026-12-24).
    box_centroid: (N, 2) float64 base-frame mean [x, y] of the LiDAR points inside each 3D box
        (``tracking.geometry.boxes.box_centroid_xy``; what ``centroid.radial_offset_m`` reads),
        NaN rows where not has3d or the box is empty; None where unknown (saved before stop 23).
    timestamp: sensor seconds of the frame, where ``run_sequence`` kept the detections for
        saving (the block itself does not know the clock); None otherwise.
    """

    boxes2d: FloatArray
    scores: FloatArray
    f2d: NDArray[np.float32]
    has3d: NDArray[np.bool_]
    boxes3d: FloatArray
    f3d: NDArray[np.float32]
    features: NDArray[np.float32]
    box_points: NDArray[np.int64] | None = None
    box_top_z: FloatArray | None = None
    box_centroid: FloatArray | None = None
    timestamp: float | None = None

    def __len__(self) -> int:
        return len(self.boxes2d)

    def to_frame_input(self, frame: int, timestamp: float | None = None):
        """The tracker's ``FrameInput``: 3D detections (with their 2D box and fused feature) and
        2D-only detections (with their re-id feature); ``timestamp`` (sensor seconds) lets the
        tracker predict over the real time."""
        from tracking.types import Detections2D, Detections3D, FrameInput

        m = self.has3d
        f2 = unit_rows(self.f2d)
        d3 = Detections3D(
            boxes=self.boxes3d[m],
            scores=self.scores[m],
            boxes2d=self.boxes2d[m],
            # the tracker compares appearance by L2 distance between unit vectors, whichever
            # feature this is (fused is unit already; re-id and F-PointNet features are not)
            features=unit_rows(self.features[m]),
            # keeps the tracks' 2D appearance current for the 2D-only round
            features2d=f2[m] if len(f2) else None,
            points=None if self.box_points is None else self.box_points[m],
            top_z=None if self.box_top_z is None else self.box_top_z[m],
            centroid=None if self.box_centroid is None else self.box_centroid[m],
        )
        d2 = Detections2D(boxes=self.boxes2d[~m], scores=self.scores[~m], features=f2[~m])
        return FrameInput(frame=frame, dets3d=d3, dets2d=d2, timestamp=timestamp)


def _check(arr: np.ndarray, shape: tuple[int | None, ...], stage: str, where: str) -> np.ndarray:
    if arr.ndim != len(shape) or any(
        s is not None and s != a for s, a in zip(shape, arr.shape, strict=True)
    ):
        raise PipelineError(
            f"{where}: stage '{stage}' returned shape {arr.shape}, expected {shape}"
        )
    if arr.dtype.kind == "f" and not np.isfinite(arr).all():
        raise PipelineError(f"{where}: stage '{stage}' returned non-finite values")
    return arr


@dataclass
class DetectionBlock:
    """The four stages and the options that glue them.

    score_threshold: drop 2D detections below it before the later stages.
    appearance: which feature 3D detections carry into the tracker — "fused" (the paper),
        "reid" (2D only; an ablation) or "f3d" (3D only; an ablation).
    """

    detector: Detector2D
    appearance_encoder: AppearanceEncoder
    box_estimator: BoxEstimator3D
    fusion: FeatureFusion | None
    score_threshold: float = 0.3
    appearance: Appearance = "fused"

    def __call__(
        self,
        image: NDArray[np.uint8],
        points_base: FloatArray,
        camera: CylindricalCamera,
        timer: StageTimer,
        where: str = "frame",
        frame: int | None = None,
    ) -> FrameDetections:
        with timer.time("detect"):
            # an oracle (labels) detector needs to know which frame it is looking at
            if getattr(self.detector, "needs_frame", False):
                # needs_frame is how a FrameDetector2D announces itself
                boxes, scores = cast(FrameDetector2D, self.detector)(image, frame=frame)
            else:
                boxes, scores = self.detector(image)
            boxes = _check(
                np.asarray(boxes, dtype=np.float64).reshape(-1, 4), (None, 4), "detect", where
            )
            scores = _check(
                np.asarray(scores, dtype=np.float64).reshape(-1), (len(boxes),), "detect", where
            )
            # a box without area has no crop and no frustum: drop it with the low scores
            keep = (
                (scores >= self.score_threshold)
                & (boxes[:, 2] > boxes[:, 0])
                & (boxes[:, 3] > boxes[:, 1])
            )
            boxes, scores = boxes[keep], scores[keep]
        n = len(boxes)
        with timer.time("crop"):
            crops = crop_panorama(image, boxes, self.appearance_encoder.input_hw)
        with timer.time("reid"):
            f2d = self.appearance_encoder(crops) if n else None
            f2d = np.zeros((0, 0), np.float32) if f2d is None else np.asarray(f2d, dtype=np.float32)
            _check(f2d, (n, None), "reid", where) if n else None
        with timer.time("frustum3d"):
            if n:
                b3, f3, valid = self.box_estimator(points_base, boxes, camera)
                b3 = np.asarray(b3, dtype=np.float64).reshape(n, 7)
                f3 = np.asarray(f3, dtype=np.float32).reshape(n, -1)
                valid = np.asarray(valid, dtype=bool).reshape(n) & np.isfinite(b3).all(axis=1)
                _check(f3, (n, None), "frustum3d", where)
                b3 = np.where(valid[:, None], b3, np.nan)
            else:
                b3, f3, valid = np.zeros((0, 7)), np.zeros((0, 0), np.float32), np.zeros(0, bool)
            # the evidence behind each box, for lifecycle.min_box_points, ground.z_m and centroid
            box_points = np.zeros(n, np.int64)
            top_z, centroid = np.full(n, np.nan), np.full((n, 2), np.nan)
            if valid.any():
                stats = box_point_stats(points_base, b3[valid])
                box_points[valid], top_z[valid], centroid[valid] = stats
        with timer.time("fusion"):
            if not n:
                feats = np.zeros((0, 0), np.float32)
            elif self.appearance == "reid":
                feats = f2d
            elif self.appearance == "f3d":
                feats = f3
            else:
                if self.fusion is None:
                    raise PipelineError(f"{where}: appearance='fused' needs a fusion model")
                feats = _check(
                    np.asarray(self.fusion(f2d, f3), dtype=np.float32), (n, None), "fusion", where
                )
        return FrameDetections(
            boxes, scores, f2d, valid, b3, f3, feats, box_points, top_z, centroid
        )
