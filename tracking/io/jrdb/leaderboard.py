"""Tracking result files for the JRDB leaderboard (2D and 3D pedestrian tracking), numpy only.

Layout and columns follow the JRDB toolkit (github.com/JRDB-dataset/jrdb_toolkit, commit
4fbf7d6): ``kitti_object_vis/kitti_object.py`` reads a submission as
``<submission>/CIWT/data/%04d.txt``, the number being the sequence's index in JRDB's test list
(``tracking.io.jrdb.sequences.sequence_index``); its TrackEval (``tracking_eval/TrackEval``,
datasets ``jrdb_2d_box.py`` / ``jrdb_3d_box.py``) reads each file as space-separated KITTI
tracking rows, one per (frame, track)::

    frame track_id Pedestrian truncated occluded alpha  c6 c7 c8 c9  c10 ... c16  score

* 2D (``JRDB2DBox``): ``c6..c9`` are the stitched-panorama box as ``x y w h`` pixels (TrackEval
  takes ``box_format='xywh'``; the toolkit's ``convert_2d`` writes the labels' ``[x, y, w, h]``
  there and its sample tracker ``CIWT/data/0000.txt`` has them), ``c10..c16`` are -1.
* 3D (``JRDB3DBox``): ``c6..c9`` are -1 and ``c10..c16`` the box as the toolkit's
  ``convert_3d`` writes predictions: ``-cy, -cz + h/2, cx, h, l, w, -rot_z`` from a base-frame
  box ``{cx, cy, cz, l, w, h, rot_z}``. (Its IoU unpacks ``c10..c16`` as ``x y z l h w ry``,
  so the two toolkit files disagree on the size order; ``size_order="iou"`` writes the order
  under which that IoU sees the true box; see docs/jrdb.md before trusting leaderboard IoUs.)

``truncated`` and ``occluded`` are 0 and ``alpha`` -1, as the converter writes them; ``score``
is the track's confidence (TrackEval's column 17). Rows come sorted by frame, then track id.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from tracking.geometry.transforms import wrap_angle
from tracking.io.jrdb.results import read_jrdb_tracking_file
from tracking.io.jrdb.sequences import JRDB_TEST_SEQUENCES, sequence_index

log = logging.getLogger(__name__)

TRACKER_FOLDER = "CIWT"  # the folder name the toolkit reads (its sample tracker's name)
PEDESTRIAN = "Pedestrian"


def leaderboard_path(out_dir: str | Path, sequence: str) -> Path:
    """``<out_dir>/CIWT/data/<index:04d>.txt`` for a JRDB sequence name."""
    return Path(out_dir) / TRACKER_FOLDER / "data" / f"{sequence_index(sequence):04d}.txt"


def _rows(
    frames: ArrayLike, track_ids: ArrayLike, boxes: ArrayLike, scores: ArrayLike | None, width: int
):
    f = np.asarray(frames, dtype=np.int64).reshape(-1)
    n = len(f)
    ids = np.asarray(track_ids, dtype=np.int64).reshape(n)
    b = np.asarray(boxes, dtype=np.float64).reshape(n, width)
    s = np.ones(n) if scores is None else np.asarray(scores, dtype=np.float64).reshape(n)
    if (f < 0).any() or (ids < 0).any():
        r = int(np.flatnonzero((f < 0) | (ids < 0))[0])
        raise ValueError(f"row {r}: frame and track id must be >= 0, got {f[r]}, {ids[r]}")
    return f, ids, b, s


def _line(frame: int, track_id: int, cells: list[str], score: float) -> str:
    return " ".join([str(frame), str(track_id), PEDESTRIAN, "0", "0", "-1", *cells, f"{score:.6f}"])


# c13..c15 for a base-frame box's sizes l, w, h. "converter": the toolkit's convert_3d (h, l, w).
# "iou": (w, h, l), the order under which the toolkit's IoU (which unpacks x y z l h w ry and,
# with ry = -yaw, lays its l across the heading) sees the box's true footprint and height.
SIZE_ORDERS = ("converter", "iou")


def format_leaderboard_3d(
    frames: ArrayLike,
    track_ids: ArrayLike,
    boxes: ArrayLike,
    scores: ArrayLike | None = None,
    size_order: str = "converter",
) -> str:
    """Text of one sequence's 3D file. boxes: (N, 7) float64 base frame [x, y, z, l, w, h, yaw]
    (x forward, y left, z up, centre of the box); a non-finite box raises ``ValueError``.
    size_order: see ``SIZE_ORDERS`` (the ground truth's files must use the same)."""
    if size_order not in SIZE_ORDERS:
        raise ValueError(f"size_order must be one of {SIZE_ORDERS}, got {size_order!r}")
    f, ids, b, s = _rows(frames, track_ids, boxes, scores, 7)
    bad = ~np.isfinite(b).all(axis=1) | ~np.isfinite(s)
    if bad.any():
        r = int(np.flatnonzero(bad)[0])
        raise ValueError(f"row {r} (frame {f[r]}, track {ids[r]}): non-finite box or score")
    x, y, z, length, width, height, yaw = b.T
    sizes = (height, length, width) if size_order == "converter" else (width, height, length)
    cols = np.stack([-y, -z + height / 2.0, x, *sizes, wrap_angle(-yaw)], axis=1)
    order = np.lexsort((ids, f))
    out = []
    for r in order:
        cells = ["-1"] * 4 + [f"{v:.6f}" for v in cols[r]]
        out.append(_line(int(f[r]), int(ids[r]), cells, float(s[r])) + "\n")
    return "".join(out)


def format_leaderboard_2d(
    frames: ArrayLike, track_ids: ArrayLike, boxes: ArrayLike, scores: ArrayLike | None = None
) -> str:
    """Text of one sequence's 2D file. boxes: (N, 4) float64 stitched-panorama pixels
    [x1, y1, x2, y2] (x2 > 3760 across the seam, kept as is). Rows whose box is not finite (a
    track not projectable) are left out, counted in a log warning."""
    f, ids, b, s = _rows(frames, track_ids, boxes, scores, 4)
    keep = np.isfinite(b).all(axis=1) & np.isfinite(s)
    if not keep.all():
        log.warning(
            "2D leaderboard: %d of %d rows without a finite box left out", (~keep).sum(), len(f)
        )
    xywh = np.column_stack([b[:, 0], b[:, 1], b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]])
    order = [r for r in np.lexsort((ids, f)) if keep[r]]
    out = []
    for r in order:
        cells = [f"{v:.2f}" for v in xywh[r]] + ["-1"] * 7
        out.append(_line(int(f[r]), int(ids[r]), cells, float(s[r])) + "\n")
    return "".join(out)


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".txt.tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)
    return path


def write_leaderboard_3d(
    out_dir: str | Path,
    sequence: str,
    frames: ArrayLike,
    track_ids: ArrayLike,
    boxes: ArrayLike,
    scores: ArrayLike | None = None,
    size_order: str = "converter",
) -> Path:
    """Write ``sequence``'s 3D tracks to ``leaderboard_path(out_dir, sequence)``; returns it."""
    text = format_leaderboard_3d(frames, track_ids, boxes, scores, size_order)
    return _write(leaderboard_path(out_dir, sequence), text)


def write_leaderboard_2d(
    out_dir: str | Path,
    sequence: str,
    frames: ArrayLike,
    track_ids: ArrayLike,
    boxes: ArrayLike,
    scores: ArrayLike | None = None,
) -> Path:
    """Write ``sequence``'s 2D tracks to ``leaderboard_path(out_dir, sequence)``; returns it."""
    return _write(
        leaderboard_path(out_dir, sequence), format_leaderboard_2d(frames, track_ids, boxes, scores)
    )


def complete_submission(out_dir: str | Path) -> list[str]:
    """Write an empty file for every JRDB test sequence that has none (the toolkit refuses a
    submission missing a file); returns the names that were filled, logged as a warning."""
    filled = []
    for name in JRDB_TEST_SEQUENCES:
        path = leaderboard_path(out_dir, name)
        if not path.is_file():
            _write(path, "")
            filled.append(name)
    if filled:
        log.warning("leaderboard: %d test sequences had no tracks, written empty: %s",
                    len(filled), ", ".join(filled))  # fmt: skip
    return filled


def submission_3d_from_results(
    results_dir: str | Path, out_dir: str | Path, size_order: str = "converter"
) -> list[str]:
    """The 3D leaderboard folder from our own JRDB result files (``<results_dir>/<seq>.txt``,
    ``tracking.io.jrdb.results``, what ``jrmot-track`` writes under ``jrdb/``), one per JRDB test
    sequence found; the others are written empty (``complete_submission``). Returns the
    sequences converted."""
    done = []
    for name in JRDB_TEST_SEQUENCES:
        path = Path(results_dir) / f"{name}.txt"
        if path.is_file():
            t = read_jrdb_tracking_file(path)
            write_leaderboard_3d(out_dir, name, t.frame, t.track_id, t.boxes, t.score, size_order)
            done.append(name)
    complete_submission(out_dir)
    return done
