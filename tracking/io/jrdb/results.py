"""JRDB 3D tracking results (and KITTI-like ground truth) as the JRDB toolkit's TrackEval reads
them: one ``SSSS.txt`` per sequence, KITTI tracking columns

    frame track_id Pedestrian truncated occluded alpha x1 y1 x2 y2 h w l x y z rotation_y [score]

with the 3D box in JRDB's KITTI-like convention (``tracking.io.jrdb.kitti_like``: position in a
y-down camera-style frame at the bottom face, ``rotation_y = -yaw``) and -1 for the unused 2D box.
In memory, boxes are canonical base-frame ``(N, 7) [x, y, z, l, w, h, yaw]`` (x forward, y left,
z up). ``tracks_from_labels_3d`` turns JRDB's own 3D JSON labels into the same type. numpy only.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tracking.geometry.transforms import FloatArray
from tracking.io.errors import DataFormatError
from tracking.io.jrdb.kitti_like import boxes_to_jrdb_kitti_like, jrdb_kitti_like_to_boxes
from tracking.io.jrdb.labels import JRDBBoxes3D
from tracking.io.kitti import read_tracking_file

PEDESTRIAN = "Pedestrian"


@dataclass(frozen=True)
class JRDBTracks:
    """Rows of one JRDB tracking file. N rows.

    frame: (N,) int64; track_id: (N,) int64; boxes: (N, 7) float64 base-frame
    [x, y, z, l, w, h, yaw]; score: (N,) float64 (1.0 where the file has no score column);
    type: (N,) str as written ("Pedestrian"); lines: (N,) int64 1-based line of each row
    (-1 for rows built in memory); source: the file (for errors).
    """

    frame: NDArray[np.int64]
    track_id: NDArray[np.int64]
    boxes: FloatArray
    score: FloatArray
    type: NDArray[np.str_]
    lines: NDArray[np.int64]
    source: str = ""

    def __len__(self) -> int:
        return len(self.frame)

    @staticmethod
    def from_arrays(
        frame: ArrayLike, track_id: ArrayLike, boxes: ArrayLike, score: ArrayLike | None = None
    ) -> JRDBTracks:
        """Tracks built in memory (type Pedestrian, score 1 unless given)."""
        n = np.asarray(frame).size
        return JRDBTracks(
            np.asarray(frame, np.int64).reshape(n),
            np.asarray(track_id, np.int64).reshape(n),
            np.asarray(boxes, np.float64).reshape(n, 7),
            np.ones(n) if score is None else np.asarray(score, np.float64).reshape(n),
            np.full(n, PEDESTRIAN),
            np.full(n, -1, np.int64),
        )


def _data_lines(path: Path) -> NDArray[np.int64]:
    text = path.read_text(encoding="utf-8", errors="replace").splitlines()
    rows = [i for i, raw in enumerate(text, 1) if raw.strip() and not raw.strip().startswith("#")]
    return np.array(rows, dtype=np.int64)


def read_jrdb_tracking_file(path: str | Path) -> JRDBTracks:
    """Read one sequence's file; ``DataFormatError`` names file, line and field."""
    p = Path(path)
    objs = read_tracking_file(p)
    lines = _data_lines(p)
    if len(lines) != len(objs):
        lines = np.arange(1, len(objs) + 1)
    sizes = objs.hwl_xyz_ry[:, :3]
    bad = np.flatnonzero((sizes <= 0).any(axis=1))
    if len(bad):
        r = int(bad[0])
        raise DataFormatError(
            p,
            f"3D box size must be > 0, got {sizes[r].tolist()}",
            line=int(lines[r]),
            field="h w l",
        )
    score = np.where(np.isfinite(objs.score), objs.score, 1.0)
    return JRDBTracks(
        objs.frame.astype(np.int64),
        objs.track_id.astype(np.int64),
        jrdb_kitti_like_to_boxes(objs.hwl_xyz_ry),
        score,
        objs.type.astype(str),
        lines,
        str(p),
    )


def format_jrdb_tracking_file(tracks: JRDBTracks, with_score: bool = True) -> str:
    """Text of a JRDB tracking file, rows sorted by frame then track id."""
    order = np.lexsort((tracks.track_id, tracks.frame))
    k = boxes_to_jrdb_kitti_like(tracks.boxes) if len(tracks) else np.zeros((0, 7))
    out = []
    for r in order:
        cells = [
            str(int(tracks.frame[r])),
            str(int(tracks.track_id[r])),
            str(tracks.type[r]),
            "0",
            "0",
            "-1",
        ]
        cells += ["-1"] * 4 + [f"{v:.6f}" for v in k[r]]
        if with_score:
            cells.append(f"{tracks.score[r]:.6f}")
        out.append(" ".join(cells) + "\n")
    return "".join(out)


def write_jrdb_tracking_file(path: str | Path, tracks: JRDBTracks, with_score: bool = True) -> None:
    """Write one sequence's tracks (``with_score=False`` for ground truth files)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(format_jrdb_tracking_file(tracks, with_score), encoding="utf-8")


def tracks_from_labels_3d(labels: Mapping[int, JRDBBoxes3D], source: str = "") -> JRDBTracks:
    """JRDB 3D JSON labels (``read_labels_3d``: {frame: boxes}) as ground-truth ``JRDBTracks``."""
    frames = [np.full(len(b), f, np.int64) for f, b in labels.items()]
    n = sum(len(b) for b in labels.values())
    return JRDBTracks(
        np.concatenate([*frames, np.zeros(0, np.int64)]),
        np.concatenate([*(b.track_id for b in labels.values()), np.zeros(0, np.int64)]),
        np.concatenate([*(b.boxes for b in labels.values()), np.zeros((0, 7))]),
        np.ones(n),
        np.full(n, PEDESTRIAN),
        np.full(n, -1, np.int64),
        source,
    )
