"""KITTI velodyne scans: ``float32`` records ``x y z reflectance`` in the velodyne frame
(x forward, y left, z up, metres)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tracking.geometry.transforms import FloatArray
from tracking.io.errors import DataFormatError, require_file


def read_velodyne(path: str | Path) -> FloatArray:
    """(N, 4) float64 [x, y, z, reflectance], velodyne frame. Non-finite points are an error."""
    p = require_file(path, "KITTI velodyne scan")
    raw = np.fromfile(p, dtype="<f4")
    if raw.size % 4:
        raise DataFormatError(
            p, f"size {raw.size * 4} bytes is not a whole number of 16-byte points", field="x y z r"
        )
    pts = raw.reshape(-1, 4).astype(np.float64)
    bad = np.argwhere(~np.isfinite(pts))
    if len(bad):
        r, c = bad[0]
        raise DataFormatError(p, f"point {r} is {pts[r].tolist()}", field="xyzr"[c])
    return pts


def write_velodyne(path: str | Path, points: FloatArray) -> None:
    """Write (N, 4) [x, y, z, reflectance] (velodyne frame) as little-endian float32."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 4:
        raise ValueError(f"velodyne points must be (N, 4) [x, y, z, reflectance], got {pts.shape}")
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    pts.astype("<f4").tofile(p)
