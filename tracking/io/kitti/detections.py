"""Public KITTI detection files used by JRMOT/AB3DMOT: RRC 2D and PointRCNN 3D (CSV, one file per
class and sequence).

RRC 2D: ``frame,x1,y1,x2,y2,score`` (pixels of camera 2).
PointRCNN 3D: ``frame,type,x1,y1,x2,y2,score,h,w,l,x,y,z,rot_y,alpha`` with type 1 Pedestrian,
2 Car, 3 Cyclist and the 3D box in the rectified camera-0 frame as in KITTI labels.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from tracking.geometry.boxes import (
    ground_to_kitti_camera,
    kitti_camera_to_ground,
    observation_angle,
)
from tracking.geometry.transforms import FloatArray
from tracking.io.errors import DataFormatError
from tracking.io.grouping import group_by_frame
from tracking.io.text_table import TextTable, read_skipping_bad_lines, read_text_table

RRC_FIELDS = ("frame", "x1", "y1", "x2", "y2", "score")
POINTRCNN_FIELDS = (
    "frame", "type", "x1", "y1", "x2", "y2", "score",
    "h", "w", "l", "x", "y", "z", "rot_y", "alpha",
)  # fmt: skip
POINTRCNN_CLASSES = {1: "Pedestrian", 2: "Car", 3: "Cyclist"}


def _check_boxes2d(table: TextTable, boxes: FloatArray, first_col: int) -> None:
    bad = np.flatnonzero((boxes[:, 2] < boxes[:, 0]) | (boxes[:, 3] < boxes[:, 1]))
    if len(bad):
        table.fail(
            int(bad[0]), first_col, f"2D box has x2 < x1 or y2 < y1: {boxes[bad[0]].tolist()}"
        )


def _check_frames(table: TextTable, frame: NDArray[np.int64]) -> None:
    bad = np.flatnonzero(frame < 0)
    if len(bad):
        table.fail(int(bad[0]), 0, f"frame index must be >= 0, got {frame[bad[0]]}")


@dataclass(frozen=True)
class Detections2DTable:
    """2D detections of one sequence. frame: (N,) int64; boxes: (N, 4) float64 [x1, y1, x2, y2]
    pixels of camera 2; score: (N,) float64 (RRC scores lie in [0, 1])."""

    frame: NDArray[np.int64]
    boxes: FloatArray
    score: FloatArray
    source: str = ""

    def __len__(self) -> int:
        return len(self.frame)

    def by_frame(self) -> dict[int, Detections2DTable]:
        """{frame: detections of that frame in file order}; frames with none are absent."""
        return {
            f: Detections2DTable(self.frame[i], self.boxes[i], self.score[i], self.source)
            for f, i in group_by_frame(self.frame).items()
        }


@dataclass(frozen=True)
class Detections3DTable:
    """3D detections of one sequence (PointRCNN format).

    frame: (N,) int64; class_id: (N,) int64 (``POINTRCNN_CLASSES``); boxes2d: (N, 4) float64
    [x1, y1, x2, y2] (the projected 3D box); score: (N,) float64 (unbounded logits);
    hwl_xyz_ry: (N, 7) float64 KITTI camera-frame boxes [h, w, l, x, y, z, ry], bottom centre;
    alpha: (N,) float64. ``boxes3d()`` gives canonical ground-frame boxes.
    """

    frame: NDArray[np.int64]
    class_id: NDArray[np.int64]
    boxes2d: FloatArray
    score: FloatArray
    hwl_xyz_ry: FloatArray
    alpha: FloatArray
    source: str = ""

    def __len__(self) -> int:
        return len(self.frame)

    def boxes3d(self) -> FloatArray:
        """(N, 7) [x, y, z, l, w, h, yaw] in the KITTI ground frame (z up, geometric centre)."""
        return kitti_camera_to_ground(self.hwl_xyz_ry)

    def select(self, index: NDArray) -> Detections3DTable:
        picked = {f.name: getattr(self, f.name)[index] for f in fields(self) if f.name != "source"}
        return Detections3DTable(**picked, source=self.source)

    def by_frame(self) -> dict[int, Detections3DTable]:
        """{frame: detections of that frame in file order}; frames with none are absent."""
        return {f: self.select(i) for f, i in group_by_frame(self.frame).items()}


def read_rrc_detections(
    path: str | Path, *, on_bad_line: str = "raise", skipped: list[DataFormatError] | None = None
) -> Detections2DTable:
    """An RRC 2D detection CSV. An empty file is a sequence without detections.

    on_bad_line: "raise" (``DataFormatError`` naming file, line and field) or "skip" (the line
    is left out and its error appended to ``skipped``).
    """
    return read_skipping_bad_lines(lambda exclude: _read_rrc(path, exclude), on_bad_line, skipped)


def _read_rrc(path: str | Path, exclude: frozenset[int]) -> Detections2DTable:
    t = read_text_table(
        path, RRC_FIELDS, what="RRC 2D detections", delimiter=",", exclude_lines=exclude
    )
    if len(t) == 0:
        return Detections2DTable(np.zeros(0, np.int64), np.zeros((0, 4)), np.zeros(0), t.path)
    frame = t.ints(0)
    _check_frames(t, frame)
    boxes = np.stack([t.floats(k) for k in range(1, 5)], axis=1)
    _check_boxes2d(t, boxes, 1)
    return Detections2DTable(frame, boxes, t.floats(5), t.path)


def read_pointrcnn_detections(
    path: str | Path, *, on_bad_line: str = "raise", skipped: list[DataFormatError] | None = None
) -> Detections3DTable:
    """A PointRCNN 3D detection CSV; sizes must be positive (``DataFormatError`` otherwise).

    on_bad_line: "raise" or "skip" (the bad line left out, its error appended to ``skipped``).
    """
    return read_skipping_bad_lines(
        lambda exclude: _read_pointrcnn(path, exclude), on_bad_line, skipped
    )


def _read_pointrcnn(path: str | Path, exclude: frozenset[int]) -> Detections3DTable:
    t = read_text_table(
        path, POINTRCNN_FIELDS, what="PointRCNN 3D detections", delimiter=",",
        exclude_lines=exclude,
    )  # fmt: skip
    if len(t) == 0:
        z = np.zeros(0)
        return Detections3DTable(
            np.zeros(0, np.int64),
            np.zeros(0, np.int64),
            np.zeros((0, 4)),
            z,
            np.zeros((0, 7)),
            z,
            t.path,
        )
    frame = t.ints(0)
    _check_frames(t, frame)
    class_id = t.ints(1)
    unknown = np.flatnonzero(~np.isin(class_id, list(POINTRCNN_CLASSES)))
    if len(unknown):
        t.fail(int(unknown[0]), 1, f"unknown class id {class_id[unknown[0]]}, expected 1, 2 or 3")
    boxes2d = np.stack([t.floats(k) for k in range(2, 6)], axis=1)
    _check_boxes2d(t, boxes2d, 2)
    hwl_xyz_ry = np.stack([t.floats(k) for k in range(7, 14)], axis=1)
    small = np.argwhere(hwl_xyz_ry[:, :3] <= 0)
    if len(small):
        r, c = small[0]
        t.fail(int(r), 7 + int(c), f"box size must be > 0, got {hwl_xyz_ry[r, c]}")
    return Detections3DTable(
        frame, class_id, boxes2d, t.floats(6), hwl_xyz_ry, t.floats(14), t.path
    )


def write_rrc_detections(path: str | Path, dets: Detections2DTable) -> None:
    """Write 2D detections in the RRC CSV layout (6 decimals)."""
    lines = [
        f"{f},{b[0]:.6f},{b[1]:.6f},{b[2]:.6f},{b[3]:.6f},{s:.6f}\n"
        for f, b, s in zip(dets.frame, dets.boxes, dets.score, strict=True)
    ]
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text("".join(lines), encoding="utf-8")


def write_pointrcnn_detections(path: str | Path, dets: Detections3DTable) -> None:
    """Write 3D detections in the PointRCNN CSV layout (4 decimals, as the public files)."""
    lines = []
    for r in range(len(dets)):
        vals = [*dets.boxes2d[r], dets.score[r], *dets.hwl_xyz_ry[r], dets.alpha[r]]
        lines.append(
            f"{dets.frame[r]},{dets.class_id[r]}," + ",".join(f"{v:.4f}" for v in vals) + "\n"
        )
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text("".join(lines), encoding="utf-8")


def detections3d_from_boxes(
    frame: NDArray,
    class_id: NDArray,
    boxes3d: NDArray,
    boxes2d: NDArray,
    score: NDArray,
    source: str = "",
) -> Detections3DTable:
    """Build a table from canonical ground-frame boxes (N, 7); alpha from the camera-frame box."""
    k = ground_to_kitti_camera(boxes3d)
    alpha = observation_angle(k)
    n = len(k)
    for name, arr in (("frame", frame), ("class_id", class_id), ("score", score)):
        if len(arr) != n:
            raise DataFormatError(
                source or "<arrays>", f"has {len(arr)} rows, boxes3d has {n}", field=name
            )
    return Detections3DTable(
        np.asarray(frame, np.int64), np.asarray(class_id, np.int64),
        np.asarray(boxes2d, np.float64).reshape(n, 4), np.asarray(score, np.float64), k, alpha, source,
    )  # fmt: skip
