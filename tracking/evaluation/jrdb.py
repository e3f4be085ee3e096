"""JRDB 3D tracking protocol, after the JRDB toolkit's TrackEval (``JRDB3DBox``, ``run_jrdb_3d.py``).

* Pedestrians only; ground truth and tracker boxes farther than ``max_distance`` (25 m) on the
  ground plane from the robot's base origin are dropped before anything else (the toolkit's
  ``main`` has no such filter: ``max_distance=inf``).
* No distractor classes, DontCare regions or minimum box height.
* Similarity: rotated 3D IoU. CLEAR-MOT counts a match at IoU >= 0.3 (the toolkit's
  ``run_jrdb_3d.py``); identity at 0.5 and HOTA over its alphas as usual.
* ``vertical_union=True`` and ``size_order="converter"`` reproduce the toolkit's IoU on the rows
  its converter writes (the union of the vertical extents; footprint ``h x w``, extent ``l``:
  ``converter_view``); off by default because the value is not an IoU. With both and no range
  limit the metrics equal the toolkit's own (tests/test_eval_jrdb_toolkit_oracle.py).
* MOTP is reported as mean IoU of the matches (the toolkit prints 1 - IoU, a distance).
* Scored per sequence and COMBINED (``evaluate_jrdb_per_sequence``); a sequence without a result
  file is an empty output (``read_jrdb_run``), as the leaderboard scores it.

Boxes are canonical base-frame ``(N, 7) [x, y, z, l, w, h, yaw]`` (``tracking.io.jrdb.results``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tracking.evaluation.benchmark import read_sequences
from tracking.evaluation.kitti import ResultFileError, check_tracking_rows, split_by_frame
from tracking.evaluation.sequence import SequenceData
from tracking.evaluation.summary import evaluate_sequences
from tracking.geometry.iou import iou3d
from tracking.io.jrdb.dataset import read_image_timestamps
from tracking.io.jrdb.labels import read_labels_3d
from tracking.io.jrdb.results import JRDBTracks, read_jrdb_tracking_file, tracks_from_labels_3d

JRDB_CLASS = "pedestrian"


@dataclass(frozen=True)
class JrdbRules:
    max_distance: float = (
        25.0  # metres on the ground plane, the toolkit's VALID_EVALUATION_DISTANCE
    )
    clear_threshold: float = 0.3
    identity_threshold: float = 0.5
    # The toolkit's vertical-union "IoU"; off: it is a bug kept only for leaderboard comparability.
    vertical_union: bool = False
    # "true": each box's own footprint l x w and height h. "converter": what the toolkit's IoU sees
    # in the rows its converter writes (``converter_view``): footprint h x w, vertical extent l.
    size_order: str = "true"

    def __post_init__(self) -> None:
        if self.size_order not in SIZE_ORDERS:
            raise ValueError(f"size_order {self.size_order!r}: expected one of {SIZE_ORDERS}")


SIZE_ORDERS = ("true", "converter")


def converter_view(boxes) -> np.ndarray:
    """Base-frame boxes (N, 7) ``[x, y, z, l, w, h, yaw]`` as the toolkit's 3D IoU sees them after
    its converter (``convert_3d``) wrote them, again as base-frame boxes.

    The converter writes ``c10..c16 = -y, -z + h/2, x, h, l, w, -yaw``; the IoU
    (``_calculate_box_ious_3d``) reads them as ``X Y Z L H W ry``: a footprint centred at
    ``(X, Z)`` (the base plane turned by 90 degrees) with ``L = h`` along the heading and
    ``W = w`` across it, and a vertical extent ``H = l`` hanging down from ``Y`` (camera y points
    down). Both boxes of a pair are turned alike, so the overlap is that of base-frame boxes with
    the same ground centre and yaw, length ``w`` along the heading (``L`` lies across it once the
    90 degree turn is undone), width ``h``, height ``l`` standing on the true bottom ``z - h/2``.
    The volume ``l w h`` is kept, so ``iou3d`` of these boxes is the toolkit's value (with
    ``vertical_union=True``: its union of the vertical extents).
    """
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    x, y, z, l, w, h, yaw = b.T
    return np.stack([x, y, z - h / 2 + l / 2, w, h, l, yaw], axis=1)


def in_range(boxes: np.ndarray, rules: JrdbRules) -> np.ndarray:
    """(N,) bool: base-frame boxes (N, 7) whose ground centre lies within ``rules.max_distance``
    of the base origin (the only ones the protocol scores)."""
    return np.hypot(boxes[:, 0], boxes[:, 1]) < rules.max_distance


def scored_rows(rows: JRDBTracks, rules: JrdbRules) -> np.ndarray:
    """Indices of the rows the protocol scores: pedestrians with an id >= 0, ``in_range``."""
    keep = np.char.lower(rows.type.astype(str)) == JRDB_CLASS
    keep &= rows.track_id >= 0
    keep &= in_range(rows.boxes, rules)
    return np.flatnonzero(keep)


def jrdb_sequence(
    name: str, gt, tracker, n_frames: int, rules: JrdbRules = JrdbRules()
) -> SequenceData:
    """``SequenceData`` of one sequence from ground truth and tracker ``JRDBTracks``."""
    g_sel, t_sel = scored_rows(gt, rules), scored_rows(tracker, rules)
    g_split = split_by_frame(gt.frame[g_sel], n_frames)
    t_split = split_by_frame(tracker.frame[t_sel], n_frames)
    gts, trks, sims, gdist, tdist, tscore = [], [], [], [], [], []
    for t in range(n_frames):
        gi, ti = g_sel[g_split[t]], t_sel[t_split[t]]
        gb, tb = gt.boxes[gi], tracker.boxes[ti]
        gts.append(gt.track_id[gi])
        trks.append(tracker.track_id[ti])
        if rules.size_order == "converter":
            gb_iou, tb_iou = converter_view(gb), converter_view(tb)
        else:
            gb_iou, tb_iou = gb, tb
        sims.append(iou3d(gb_iou, tb_iou, vertical_union=rules.vertical_union))
        gdist.append(np.hypot(gb[:, 0], gb[:, 1]))
        tdist.append(np.hypot(tb[:, 0], tb[:, 1]))
        tscore.append(tracker.score[ti])
    return SequenceData(
        gts, trks, sims, name=name, gt_distance=gdist, tracker_distance=tdist, tracker_scores=tscore
    ).validated()


def jrdb_sequences(
    gt: Mapping[str, JRDBTracks],
    results: Mapping[str, JRDBTracks],
    n_frames: Mapping[str, int] | None = None,
    rules: JrdbRules = JrdbRules(),
) -> list[SequenceData]:
    """Scored sequences from ``JRDBTracks`` per sequence name (a missing result = no output)."""
    seqs = []
    for name, g in gt.items():
        r = results.get(name) or JRDBTracks.from_arrays([], [], np.zeros((0, 7)))
        # the frame range is the ground truth's: results past it are refused, not scored
        frames = n_frames[name] if n_frames else int(g.frame.max(initial=-1)) + 1
        for rows in (g, r):
            _check_rows(rows, name, frames)
        seqs.append(jrdb_sequence(name, g, r, frames, rules))
    return seqs


def _check_rows(rows: JRDBTracks, name: str, n_frames: int) -> None:
    """``check_tracking_rows`` for rows read from a text file; rows from JSON labels or built in
    memory have no line (-1), so their frame range and duplicate ids are named by frame."""
    path = rows.source or name
    if (rows.lines >= 0).all():
        check_tracking_rows(path, rows.frame, rows.track_id, rows.type, rows.lines, n_frames)
        return
    _check_result_frames(rows, n_frames, "the ground truth", path)
    valid = np.flatnonzero(rows.track_id >= 0)
    pairs, counts = np.unique(
        np.stack([rows.frame[valid], rows.track_id[valid]], axis=1), axis=0, return_counts=True
    )
    if (counts > 1).any():
        f, tid = pairs[np.flatnonzero(counts > 1)[0]]
        raise ResultFileError(path, None, f"track id {tid} appears twice in frame {f}", "track_id")
    check_tracking_rows(path, rows.frame, rows.track_id, rows.type, rows.lines, None)


def evaluate_jrdb_tracks(
    gt: Mapping[str, JRDBTracks],
    results: Mapping[str, JRDBTracks],
    n_frames: Mapping[str, int] | None = None,
    rules: JrdbRules = JrdbRules(),
) -> dict[str, dict[str, float]]:
    """Metrics of in-memory ``JRDBTracks`` per sequence name: {"pedestrian": {metric: value}}."""
    seqs = jrdb_sequences(gt, results, n_frames, rules)
    return {JRDB_CLASS: evaluate_sequences(seqs, rules.clear_threshold, rules.identity_threshold)}


def _gt_candidates(gt_dir: Path, name: str) -> list[Path]:
    return [
        gt_dir / "label_02" / f"{name}.txt",
        gt_dir / f"{name}.txt",
        gt_dir / "labels" / "labels_3d" / f"{name}.json",
        gt_dir / "labels_3d" / f"{name}.json",
        gt_dir / f"{name}.json",
    ]


def jrdb_gt_sequences(gt_dir: str | Path) -> list[str]:
    """Sequence names of a JRDB ground-truth folder (KITTI-like ``.txt`` or JRDB ``.json``)."""
    root = Path(gt_dir)
    for folder, ext in (
        (root / "label_02", "txt"), (root / "labels" / "labels_3d", "json"),
        (root / "labels_3d", "json"), (root, "txt"), (root, "json"),
    ):  # fmt: skip
        names = sorted(p.stem for p in folder.glob(f"*.{ext}"))
        if names:
            return names
    raise FileNotFoundError(f"no JRDB ground truth (label_02/*.txt or labels_3d/*.json) in {root}")


def read_jrdb_gt(gt_dir: str | Path, name: str) -> JRDBTracks:
    """Ground truth of one sequence: KITTI-like ``label_02/NAME.txt`` or JRDB ``NAME.json``."""
    return _read_gt(gt_dir, name)[0]


def _read_gt(gt_dir: str | Path, name: str) -> tuple[JRDBTracks, int, str]:
    """Ground truth of one sequence, its frame count and where that count comes from.

    The count is the sequence's, never the results': the image timestamps
    (``gt_dir/timestamps/NAME/frames_img.json``) when there, else the frames JRDB's JSON labels
    list (empty ones included), else the last ground-truth row of a ``.txt`` file.
    """
    for path in _gt_candidates(Path(gt_dir), name):
        if path.is_file():
            if path.suffix == ".json":
                labels = read_labels_3d(path)
                gt = tracks_from_labels_3d(labels, str(path))
                n, how = max(labels, default=-1) + 1, f"the frames listed in {path}"
            else:
                gt = read_jrdb_tracking_file(path)
                n, how = int(gt.frame.max(initial=-1)) + 1, f"the last ground-truth frame of {path}"
            stamps = Path(gt_dir) / "timestamps" / name / "frames_img.json"
            if stamps.is_file():
                n, how = max(read_image_timestamps(stamps), default=-1) + 1, f"{stamps}"
            return gt, n, how
    raise FileNotFoundError(f"ground truth for sequence {name} not found under {gt_dir}")


def _check_result_frames(res: JRDBTracks, n_frames: int, how: str, path: str = "") -> None:
    """A result row outside the ground truth's frames 0..n-1 means the frames do not line up
    (e.g. a file shifted by one): scoring it would be silently wrong, so it is refused."""
    out = np.flatnonzero((res.frame < 0) | (res.frame >= n_frames))
    if len(out):
        r = int(out[0])
        line = int(res.lines[r]) if res.lines[r] >= 0 else None
        raise ResultFileError(
            path or res.source,
            line,
            f"frame {res.frame[r]} outside the ground truth's frames 0..{n_frames - 1} "
            f"({len(out)} rows; range from {how}; pass --seqmap to state the frame count)",
            "frame",
        )


def read_jrdb_layout(
    gt_dir: str | Path,
    results_dir: str | Path,
    seqmap: str | Path | None = None,
    sequences: Sequence[str] | None = None,
    strict: bool = True,
) -> tuple[dict[str, JRDBTracks], dict[str, JRDBTracks], dict[str, int]]:
    """Ground truth, results and frame counts per sequence from a JRDB layout.

    Ground truth: ``gt_dir/label_02/NAME.txt`` (KITTI-like), ``gt_dir/NAME.txt``, or JRDB's JSON
    labels ``gt_dir/labels/labels_3d/NAME.json`` (a JRDB dataset root) / ``gt_dir/NAME.json``.
    Results: ``results_dir/NAME.txt``. Sequences from ``seqmap``, ``sequences`` or the gt files.
    Frame counts from ``seqmap``, else from the ground truth (``_read_gt``): a result frame
    outside them is a ``ResultFileError``. A missing result file is a ``FileNotFoundError`` when
    ``strict``, else an empty output (``read_jrdb_run`` says which are missing).
    """
    gt, res, n_frames, _ = read_jrdb_run(gt_dir, results_dir, seqmap, sequences, strict)
    return gt, res, n_frames


def read_jrdb_run(
    gt_dir: str | Path,
    results_dir: str | Path,
    seqmap: str | Path | None = None,
    sequences: Sequence[str] | None = None,
    strict: bool = False,
) -> tuple[dict[str, JRDBTracks], dict[str, JRDBTracks], dict[str, int], list[str]]:
    """``read_jrdb_layout`` plus the sequences that have no result file, in sequence order.

    A missing result counts as a tracker that output nothing for that sequence (every ground
    truth box a miss), as the JRDB leaderboard scores a submission without a sequence's file
    (``tracking.io.jrdb.leaderboard.complete_submission`` writes empty files for them); with
    ``strict`` it is a ``FileNotFoundError`` naming every missing file.
    """
    res_dir = Path(results_dir)
    if not res_dir.is_dir():
        raise FileNotFoundError(f"results folder not found: {res_dir}")
    if seqmap is not None:
        infos: dict[str, int | None] = {s.name: s.n_frames for s in read_sequences(seqmap)}
    else:
        infos = dict.fromkeys(sequences or jrdb_gt_sequences(gt_dir))
    missing = [n for n in infos if not (res_dir / f"{n}.txt").is_file()]
    if missing and strict:
        raise FileNotFoundError(
            f"{len(missing)} of {len(infos)} result files missing in {res_dir}: "
            + ", ".join(f"{n}.txt" for n in missing)
        )
    gt, res, n_frames = {}, {}, {}
    for name, count in infos.items():
        gt[name], gt_count, how = _read_gt(gt_dir, name)
        if name in missing:
            res[name] = JRDBTracks.from_arrays([], [], np.zeros((0, 7)))
        else:
            res[name] = read_jrdb_tracking_file(res_dir / f"{name}.txt")
        if count is None:
            count = gt_count
            _check_result_frames(res[name], count, how)
        n_frames[name] = count
    return gt, res, n_frames, missing


def evaluate_jrdb_per_sequence(
    gt: Mapping[str, JRDBTracks],
    results: Mapping[str, JRDBTracks],
    n_frames: Mapping[str, int] | None = None,
    rules: JrdbRules = JrdbRules(),
    on_sequence=None,
) -> dict[str, dict[str, float]]:
    """Metrics per sequence and over all of them, as TrackEval prints them:
    ``{sequence: {metric: value}, ..., "COMBINED": {metric: value}}``.

    COMBINED is scored from the pooled counts of every sequence (not a mean of the rows).
    ``on_sequence(name)`` is called after each sequence is read and scored (progress).
    """
    seqs = []
    out: dict[str, dict[str, float]] = {}
    for name in gt:
        (seq,) = jrdb_sequences({name: gt[name]}, results, n_frames, rules)
        seqs.append(seq)
        out[name] = evaluate_sequences([seq], rules.clear_threshold, rules.identity_threshold)
        if on_sequence is not None:
            on_sequence(name)
    if COMBINED in gt:
        raise ValueError(f"a sequence may not be named {COMBINED}")
    out[COMBINED] = evaluate_sequences(seqs, rules.clear_threshold, rules.identity_threshold)
    return out


COMBINED = "COMBINED"


def evaluate_jrdb(
    gt_dir: str | Path,
    results_dir: str | Path,
    seqmap: str | Path | None = None,
    rules: JrdbRules = JrdbRules(),
    sequences: Sequence[str] | None = None,
) -> dict[str, dict[str, float]]:
    """JRDB 3D metrics from files (layout: ``read_jrdb_layout``); results in the JRDB tracking
    format (``tracking.io.jrdb.results``). Frame counts from ``seqmap``, else the files."""
    gt, res, n_frames = read_jrdb_layout(gt_dir, results_dir, seqmap, sequences)
    return evaluate_jrdb_tracks(gt, res, n_frames, rules)
