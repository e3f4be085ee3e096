"""Where the files of a JRDB root live, and reading one frame's LiDAR into the base frame.

JRDB layout (train/test split roots)::

    calibration/{defaults,cameras}.yaml
    images/image_stitched/<seq>/<frame:06d>.jpg     images/image_<k>/<seq>/<frame:06d>.jpg
    pointclouds/{upper,lower}_velodyne/<seq>/<frame:06d>.pcd
    labels/labels_3d/<seq>.json                     labels/labels_2d_stitched/<seq>.json
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from datamodules.errors import DataFormatError
from datamodules.jrdb.calibration import LIDARS, JrdbCalibration
from datamodules.jrdb.pcd import read_pcd
from tracking.geometry.transforms import FloatArray

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class JrdbLayout:
    """Paths under a JRDB root (see the module docstring)."""

    root: Path

    def __init__(self, root: str | Path) -> None:
        object.__setattr__(self, "root", Path(root))

    @property
    def calibration_dir(self) -> Path:
        return self.root / "calibration"

    def pointcloud(self, lidar: str, seq: str, frame: int) -> Path:
        if lidar not in LIDARS:
            raise ValueError(f"lidar must be one of {LIDARS}, got {lidar!r}")
        return self.root / "pointclouds" / lidar / seq / f"{frame:06d}.pcd"

    def image(self, seq: str, frame: int, camera: str = "stitched") -> Path:
        """camera: "stitched" or a single camera index "0".."9"."""
        return self.root / "images" / f"image_{camera}" / seq / f"{frame:06d}.jpg"

    def labels_3d(self, seq: str) -> Path:
        return self.root / "labels" / "labels_3d" / f"{seq}.json"

    def labels_2d(self, seq: str) -> Path:
        return self.root / "labels" / "labels_2d_stitched" / f"{seq}.json"

    def sequences(self) -> list[str]:
        """Sequence names: folders under pointclouds/upper_velodyne, sorted."""
        base = self.root / "pointclouds" / LIDARS[0]
        if not base.is_dir():
            raise FileNotFoundError(f"JRDB point clouds not found: {base}")
        return sorted(p.name for p in base.iterdir() if p.is_dir())

    def frames(self, seq: str) -> list[int]:
        """Frame indices of ``seq`` with an upper-velodyne scan, sorted."""
        folder = self.root / "pointclouds" / LIDARS[0] / seq
        if not folder.is_dir():
            raise FileNotFoundError(f"JRDB sequence not found: {folder}")
        return sorted(int(p.stem) for p in folder.glob("*.pcd") if p.stem.isdigit())


def read_frame_points(
    layout: JrdbLayout, calib: JrdbCalibration, seq: str, frame: int
) -> FloatArray:
    """Both velodynes of one frame, merged, in the base frame.

    Returns (N, 5) float64 [x, y, z, intensity, lidar] with lidar 0 = upper, 1 = lower.
    Points with a non-finite coordinate (no return) are dropped, counted in a log warning.
    """
    parts = []
    for k, lidar in enumerate(LIDARS):
        path = layout.pointcloud(lidar, seq, frame)
        cloud = read_pcd(path)
        if "intensity" not in cloud.columns:
            raise DataFormatError(
                path, f"missing (has {' '.join(cloud.fields)})", field="intensity"
            )
        xyz = cloud.xyz()
        finite = np.isfinite(xyz).all(axis=1)
        if not finite.all():
            log.warning(
                "%s: dropped %d of %d points with non-finite x/y/z", path, (~finite).sum(), len(xyz)
            )
        base = calib.lidar_to_base[lidar].apply(xyz[finite])
        intensity = cloud.columns["intensity"].astype(np.float64)[finite]
        parts.append(np.column_stack([base, intensity, np.full(len(base), float(k))]))
    return np.concatenate(parts, axis=0)
