"""KITTI label and result files: tracking ``label_02/SSSS.txt`` (17 columns, +score for results)
and object ``label_2/NNNNNN.txt`` (15 columns, +score for results).

3D boxes are kept as stored, ``hwl_xyz_ry (N, 7) [h, w, l, x, y, z, rotation_y]`` in the rectified
camera-0 frame (x right, y down, z forward; (x, y, z) the bottom-face centre);
``KittiObjects.boxes3d()`` gives the project's canonical ``(N, 7) [x, y, z, l, w, h, yaw]`` in the
KITTI ground frame. 2D boxes are ``(N, 4) [x1, y1, x2, y2]`` pixels of camera 2.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from tracking.geometry.boxes import kitti_camera_to_ground
from tracking.geometry.transforms import FloatArray
from tracking.io.errors import DataFormatError
from tracking.io.grouping import group_by_frame
from tracking.io.text_table import TextTable, read_text_table

OBJECT_FIELDS = (
    "type", "truncated", "occluded", "alpha", "x1", "y1", "x2", "y2",
    "h", "w", "l", "x", "y", "z", "rotation_y", "score",
)  # fmt: skip
TRACKING_FIELDS = ("frame", "track_id", *OBJECT_FIELDS)
# KITTI writes these placeholders for rows without a 3D box (DontCare): dims -1, location -1000.
_NO_3D_LOCATION = -1000.0


@dataclass(frozen=True)
class KittiObjects:
    """Rows of a KITTI label/result file, batched. N rows; frame order as in the file.

    frame: (N,) int64 (-1 for object labels, which have no frame column)
    track_id: (N,) int64 (-1 for DontCare and for object labels)
    type: (N,) str ("Car", "Pedestrian", "DontCare", ...)
    truncated: (N,) float64; occluded: (N,) int64; alpha: (N,) float64 radians
    boxes2d: (N, 4) float64 [x1, y1, x2, y2] pixels
    hwl_xyz_ry: (N, 7) float64 KITTI camera-frame 3D boxes (see module docstring)
    score: (N,) float64, NaN where the file has no score column
    source: the file the rows came from (for error messages)
    line: (N,) int64 1-based line of each row in ``source`` (None for rows built in memory)
    """

    frame: NDArray[np.int64]
    track_id: NDArray[np.int64]
    type: NDArray[np.str_]
    truncated: FloatArray
    occluded: NDArray[np.int64]
    alpha: FloatArray
    boxes2d: FloatArray
    hwl_xyz_ry: FloatArray
    score: FloatArray
    source: str = ""
    line: NDArray[np.int64] | None = None

    def __len__(self) -> int:
        return len(self.frame)

    @staticmethod
    def empty(source: str = "") -> KittiObjects:
        return KittiObjects(
            frame=np.zeros(0, np.int64),
            track_id=np.zeros(0, np.int64),
            type=np.zeros(0, dtype="<U16"),
            truncated=np.zeros(0),
            occluded=np.zeros(0, np.int64),
            alpha=np.zeros(0),
            boxes2d=np.zeros((0, 4)),
            hwl_xyz_ry=np.zeros((0, 7)),
            score=np.zeros(0),
            source=source,
        )

    def select(self, index: NDArray) -> KittiObjects:
        """Rows picked by a boolean mask or an index array (same ``source``)."""
        picked = {f.name: getattr(self, f.name)[index] for f in fields(self) if f.name != "source"}
        return KittiObjects(**picked, source=self.source)

    @property
    def has_box3d(self) -> NDArray[np.bool_]:
        """(N,) rows with a real 3D box (positive sizes, not the -1000 DontCare placeholder)."""
        k = self.hwl_xyz_ry
        sized = np.all(k[:, :3] > 0, axis=1)
        placed = np.all(k[:, 3:6] > _NO_3D_LOCATION, axis=1)
        return np.asarray(sized & placed, dtype=bool)

    def boxes3d(self) -> FloatArray:
        """Canonical (N, 7) [x, y, z, l, w, h, yaw] in the KITTI ground frame (z up, centre).

        Raises ``DataFormatError`` naming the row's line if a row has no 3D box; select
        ``has_box3d`` rows first (DontCare rows never have one).
        """
        bad = np.flatnonzero(~self.has_box3d)
        if len(bad):
            r = int(bad[0])
            raise DataFormatError(
                self.source,
                f"row {r} (frame {self.frame[r]}, type {self.type[r]}) has no 3D box; "
                "select rows with has_box3d first",
                field="h w l x y z",
            )
        return kitti_camera_to_ground(self.hwl_xyz_ry)

    def frames(self) -> NDArray[np.int64]:
        """Sorted distinct frame indices that have at least one row."""
        return np.unique(self.frame)

    def by_frame(self) -> dict[int, KittiObjects]:
        """{frame: rows of that frame}, rows kept in file order; frames without rows are absent."""
        return {f: self.select(i) for f, i in group_by_frame(self.frame).items()}

    def iter_frames(self, n_frames: int) -> Iterator[tuple[int, KittiObjects]]:
        """``(frame, rows)`` for every frame 0..n_frames-1, empty rows for frames without any."""
        groups = self.by_frame()
        for f in range(n_frames):
            yield f, groups.get(f, KittiObjects.empty(self.source))


def _objects_from_table(table: TextTable, offset: int) -> KittiObjects:
    """Columns of ``table`` from ``offset`` on are the 15/16 object columns."""
    o = offset
    n = len(table)
    if n == 0:
        return KittiObjects.empty(table.path)
    if offset:
        frame, track_id = table.ints(0), table.ints(1)
    else:
        frame = track_id = np.full(n, -1, dtype=np.int64)
    boxes2d = np.stack([table.floats(o + k) for k in range(4, 8)], axis=1)
    hwl_xyz_ry = np.stack([table.floats(o + k) for k in range(8, 15)], axis=1)
    has_score = table.n_present == len(table.fields)
    score = table.floats(o + 15) if has_score else np.full(n, np.nan)
    # No x2 >= x1 check: published result files hold boxes clipped to nothing at the image border
    # (x1 = 1242.6 > x2 = 1242); trackeval scores them as empty boxes, and so must we.
    return KittiObjects(
        frame=frame,
        track_id=track_id,
        type=table.column(o).astype("<U16"),
        truncated=table.floats(o + 1),
        occluded=table.ints(o + 2),
        alpha=table.floats(o + 3),
        boxes2d=boxes2d,
        hwl_xyz_ry=hwl_xyz_ry,
        score=score,
        source=table.path,
        line=table.lines,
    )


def read_tracking_file(path: str | Path) -> KittiObjects:
    """A KITTI tracking label or result file (17 columns, or 18 with a score)."""
    table = read_text_table(path, TRACKING_FIELDS, what="KITTI tracking file", optional_fields=1)
    return _objects_from_table(table, offset=2)


def read_object_label(path: str | Path) -> KittiObjects:
    """A KITTI object label or result file (15 columns, or 16 with a score); frame is -1."""
    table = read_text_table(path, OBJECT_FIELDS, what="KITTI object label", optional_fields=1)
    return _objects_from_table(table, offset=0)


def _object_columns(objs: KittiObjects, r: int) -> str:
    b, k = objs.boxes2d[r], objs.hwl_xyz_ry[r]
    t = objs.truncated[r]
    # tracking files store truncation as an integer level and trackeval parses it with int()
    trunc = str(int(t)) if t == int(t) else f"{t:.2f}"
    cells = [objs.type[r], trunc, str(int(objs.occluded[r]))]
    cells += [f"{objs.alpha[r]:.6f}"] + [f"{v:.6f}" for v in b] + [f"{v:.6f}" for v in k]
    if np.isfinite(objs.score[r]):
        cells.append(f"{objs.score[r]:.6f}")
    return " ".join(cells)


def _check_score_column(objs: KittiObjects) -> None:
    has = np.isfinite(objs.score)
    if has.any() and not has.all():
        r = int(np.flatnonzero(~has)[0])
        raise ValueError(f"writing {objs.source or 'rows'}: row {r} has no score but others do")


def format_tracking_file(objs: KittiObjects) -> str:
    """Text of a tracking file, rows sorted by frame (stable); score column when scores are set."""
    _check_score_column(objs)
    order = np.argsort(objs.frame, kind="stable")
    lines = [f"{objs.frame[r]} {objs.track_id[r]} {_object_columns(objs, r)}" for r in order]
    return "".join(line + "\n" for line in lines)


def write_tracking_file(path: str | Path, objs: KittiObjects) -> None:
    """Write rows as a KITTI tracking label/result file (what trackeval's KITTI reader takes)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(format_tracking_file(objs), encoding="utf-8")


def write_object_label(path: str | Path, objs: KittiObjects) -> None:
    """Write rows as a KITTI object label/result file (frame and track id are dropped)."""
    _check_score_column(objs)
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(
        "".join(_object_columns(objs, r) + "\n" for r in range(len(objs))), encoding="utf-8"
    )
