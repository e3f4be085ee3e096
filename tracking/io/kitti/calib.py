"""KITTI calibration files (tracking ``calib/SSSS.txt`` and object ``calib/NNNNNN.txt``).

Frames: velodyne V (x forward, y left, z up), camera-0 C0, rectified camera-0 R (x right, y down,
z forward; where labels live), and the project's KITTI ground frame G = R rotated to z-up
(``tracking.geometry.boxes.KITTI_CAM_TO_GROUND``). ``P0..P3`` map points in R to pixels of
camera 0..3 (camera 2 is the left colour camera of ``image_02`` / ``image_2``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from tracking.geometry.boxes import KITTI_CAM_TO_GROUND
from tracking.geometry.projection import PinholeCamera
from tracking.geometry.transforms import FloatArray, RigidTransform
from tracking.io.errors import DataFormatError, require_file

# The tracking devkit writes ``R_rect``/``Tr_velo_cam``/``Tr_imu_velo`` (no colon); the object
# devkit (and most redistributed tracking calib files) write the names on the right.
_ALIASES = {"R_rect": "R0_rect", "Tr_velo_cam": "Tr_velo_to_cam", "Tr_imu_velo": "Tr_imu_to_velo"}
_SHAPES = {
    "P0": (3, 4),
    "P1": (3, 4),
    "P2": (3, 4),
    "P3": (3, 4),
    "R0_rect": (3, 3),
    "Tr_velo_to_cam": (3, 4),
    "Tr_imu_to_velo": (3, 4),
}
_REQUIRED = ("P0", "P1", "P2", "P3", "R0_rect", "Tr_velo_to_cam")


@dataclass(frozen=True)
class KittiCalib:
    """One KITTI calibration.

    P: (4, 3, 4) float64, ``P[k]`` projects rectified-camera-0 points (R) to camera k's pixels.
    R0_rect: (3, 3) float64, camera 0 -> rectified camera 0. Tr_velo_to_cam: (3, 4) float64,
    velodyne -> camera 0. Tr_imu_to_velo: (3, 4) float64 or None when the file has none.
    """

    P: FloatArray
    R0_rect: FloatArray
    Tr_velo_to_cam: FloatArray
    Tr_imu_to_velo: FloatArray | None = None
    source: str = ""

    def velo_to_rect(self) -> RigidTransform:
        """Velodyne V -> rectified camera-0 R."""
        rect = RigidTransform(self.R0_rect, np.zeros(3))
        return rect.compose(RigidTransform.from_matrix(self.Tr_velo_to_cam))

    def velo_to_ground(self) -> RigidTransform:
        """Velodyne V -> KITTI ground frame G (where the project's canonical boxes live)."""
        return rect_to_ground().compose(self.velo_to_rect())

    def camera(self, index: int = 2, *, width: int, height: int) -> PinholeCamera:
        """Pinhole camera ``index`` taking points in the ground frame G.

        width, height: the image size in pixels (KITTI images differ per sequence: 1224-1242 x
        370-376), needed by callers that clip boxes to the image.
        """
        if not 0 <= index < 4:
            raise ValueError(f"KITTI camera index must be 0..3, got {index}")
        return PinholeCamera(
            P=self.P[index], width=width, height=height, to_camera=rect_to_ground().inverse()
        )


def rect_to_ground() -> RigidTransform:
    """Rectified camera-0 frame R (x right, y down, z forward) -> ground frame G (z up)."""
    return RigidTransform(KITTI_CAM_TO_GROUND.copy(), np.zeros(3))


def parse_kitti_calib(text: str, source: str = "<string>") -> KittiCalib:
    """Parse the text of a KITTI calib file; ``DataFormatError`` names the line and key."""
    values: dict[str, NDArray] = {}
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        key, _, rest = line.partition(" ")
        key = key.rstrip(":")
        key = _ALIASES.get(key, key)
        if key not in _SHAPES:
            continue  # other keys (e.g. per-camera raw calibration) are not used here
        try:
            nums = np.array([float(t) for t in rest.split()], dtype=np.float64)
        except ValueError as exc:
            raise DataFormatError(
                source, f"not a number list ({exc})", line=number, field=key
            ) from None
        shape = _SHAPES[key]
        if nums.size != shape[0] * shape[1]:
            raise DataFormatError(
                source,
                f"expected {shape[0] * shape[1]} numbers, got {nums.size}",
                line=number,
                field=key,
            )
        if not np.isfinite(nums).all():
            raise DataFormatError(source, "non-finite value", line=number, field=key)
        values[key] = nums.reshape(shape)
    for key in _REQUIRED:
        if key not in values:
            raise DataFormatError(source, "missing calibration key", field=key)
    return KittiCalib(
        P=np.stack([values[f"P{k}"] for k in range(4)]),
        R0_rect=values["R0_rect"],
        Tr_velo_to_cam=values["Tr_velo_to_cam"],
        Tr_imu_to_velo=values.get("Tr_imu_to_velo"),
        source=source,
    )


def read_kitti_calib(path: str | Path) -> KittiCalib:
    """Read a KITTI tracking or object calibration file (both key spellings accepted)."""
    p = require_file(path, "KITTI calibration")
    return parse_kitti_calib(p.read_text(encoding="utf-8-sig", errors="replace"), str(p))


def format_kitti_calib(calib: KittiCalib) -> str:
    """The object-devkit spelling (``KEY: v ...``, 12 significant digits) of ``calib``."""

    def row(key: str, m: NDArray) -> str:
        return f"{key}: " + " ".join(f"{v:.12e}" for v in np.asarray(m).ravel())

    lines = [row(f"P{k}", calib.P[k]) for k in range(4)]
    lines += [row("R0_rect", calib.R0_rect), row("Tr_velo_to_cam", calib.Tr_velo_to_cam)]
    if calib.Tr_imu_to_velo is not None:
        lines.append(row("Tr_imu_to_velo", calib.Tr_imu_to_velo))
    return "\n".join(lines) + "\n"


def write_kitti_calib(path: str | Path, calib: KittiCalib) -> None:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(format_kitti_calib(calib), encoding="utf-8")
