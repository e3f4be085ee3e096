"""One synchronised sensor frame (panorama + LiDAR) and the protocol every frame source follows.

Frames are what the detection block eats. Points are always handed out in the robot's **base
frame** (JRDB: x forward, y left, z up, metres); the per-sensor clouds are kept too (in their own
sensor frames) so that a source can be re-recorded exactly (e.g. written to a rosbag).
"""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from tracking.geometry.projection import CylindricalCamera
from tracking.geometry.transforms import FloatArray, RigidTransform

log = logging.getLogger(__name__)

LIDARS = ("upper", "lower")


class SourceError(ValueError):
    """A frame source that cannot deliver: missing topic/folder/calibration, undecodable data.

    The message names the file (bag, folder), the frame or message and the field.
    """


@dataclass
class SensorFrame:
    """One frame of one sequence.

    sequence: sequence (or bag) name. frame: 0-based frame index, strictly increasing.
    timestamp: seconds (sensor clock). image: (H, W, 3) uint8 RGB stitched panorama.
    clouds: per-LiDAR (N_k, 4) float64 [x, y, z, intensity] in that LiDAR's own frame (keys from
    ``LIDARS``; intensity as the sensor/file gives it); a LiDAR missing from the frame is absent.
    image_bytes: the encoded file the image was decoded from (JPEG/PNG), when the source has it,
    so that re-recording it (e.g. into a bag) reproduces the very same pixels.
    """

    sequence: str
    frame: int
    timestamp: float
    image: NDArray[np.uint8]
    clouds: Mapping[str, FloatArray]
    image_bytes: bytes | None = None

    def points_base(self, lidar_to_base: Mapping[str, RigidTransform]) -> FloatArray:
        """(N, 4) float64 [x, y, z, intensity] of all scans, xyz moved to the base frame
        (upper scan first, then lower)."""
        parts = []
        for k in LIDARS:
            if k in self.clouds:
                c = np.asarray(self.clouds[k], dtype=np.float64).reshape(-1, 4)
                parts.append(np.column_stack([lidar_to_base[k].apply(c[:, :3]), c[:, 3]]))
        if not parts:
            return np.zeros((0, 4))
        return np.concatenate(parts, axis=0)


@dataclass
class SkipCounter:
    """Counted, logged skips of a source (what was skipped and why), for the run's report."""

    counts: Counter[str] = field(default_factory=Counter)

    def skip(self, reason: str, message: str) -> None:
        self.counts[reason] += 1
        log.warning("skipped: %s (%s)", message, reason)

    def as_dict(self) -> dict[str, int]:
        return dict(self.counts)


class FrameSource(Protocol):
    """A sequence of ``SensorFrame``s with the calibration needed to use them."""

    name: str
    camera: CylindricalCamera  # the stitched panorama's model, points in the base frame
    lidar_to_base: Mapping[str, RigidTransform]
    skips: SkipCounter

    def __iter__(self) -> Iterator[SensorFrame]: ...
