"""The four stages of the detection block, as protocols, and a per-stage stopwatch.

Frames: images are (H, W, 3) uint8 RGB stitched panoramas; 2D boxes (N, 4) float64
[x1, y1, x2, y2] panorama pixels (x1 in [0, W), x2 may exceed W across the seam); points (P, 3)
float64 in the base frame; 3D boxes (N, 7) float64 [x, y, z, l, w, h, yaw] in the base frame.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from tracking.geometry.projection import CylindricalCamera
from tracking.geometry.transforms import FloatArray

STAGES = ("detect", "crop", "reid", "frustum3d", "fusion", "track")


class Detector2D(Protocol):
    """image (H, W, 3) uint8 RGB -> boxes (N, 4) float64 xyxy panorama pixels, scores (N,) float64."""

    def __call__(self, image: NDArray[np.uint8]) -> tuple[FloatArray, FloatArray]: ...


class FrameDetector2D(Protocol):
    """A ``Detector2D`` that also needs the frame index (an oracle reading that frame's labels);
    it says so with a true ``needs_frame``."""

    needs_frame: bool

    def __call__(
        self, image: NDArray[np.uint8], frame: int | None = None
    ) -> tuple[FloatArray, FloatArray]: ...


class AppearanceEncoder(Protocol):
    """crops (N, h, w, 3) uint8 RGB -> (N, D2) float32 2D appearance features (re-id)."""

    input_hw: tuple[int, int]

    def __call__(self, crops: NDArray[np.uint8]) -> NDArray[np.float32]: ...


class BoxEstimator3D(Protocol):
    """Per 2D box, its LiDAR frustum -> an oriented 3D box and a 3D shape feature.

    Returns boxes (N, 7) float64 base frame, features (N, D3) float32, valid (N,) bool (False where
    the frustum held too few points: that detection stays 2D-only).
    """

    def __call__(
        self, points: FloatArray, boxes2d: FloatArray, camera: CylindricalCamera
    ) -> tuple[FloatArray, NDArray[np.float32], NDArray[np.bool_]]: ...


class FeatureFusion(Protocol):
    """f2d (N, D2), f3d (N, D3) float32 -> (N, D) float32 fused appearance embedding."""

    def __call__(
        self, f2d: NDArray[np.float32], f3d: NDArray[np.float32]
    ) -> NDArray[np.float32]: ...


@dataclass
class StageTimer:
    """Accumulates wall-clock seconds per stage (and per frame) for the latency report."""

    seconds: dict[str, list[float]] = field(default_factory=dict)

    @contextmanager
    def time(self, stage: str) -> Iterator[None]:
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.seconds.setdefault(stage, []).append(time.perf_counter() - t0)

    def summary_ms(self) -> dict[str, dict[str, float]]:
        """{stage: {"mean_ms", "median_ms", "p90_ms", "calls"}}."""
        out = {}
        for stage, s in self.seconds.items():
            a = np.asarray(s) * 1e3
            out[stage] = {
                "mean_ms": float(a.mean()),
                "median_ms": float(np.median(a)),
                "p90_ms": float(np.percentile(a, 90)),
                "calls": len(a),
            }
        return out
