"""KITTI tracking protocols: 2D as TrackEval's ``Kitti2DBox`` applies it; the same rules with 3D
IoU (``mode="kitti3d"``) serve the per-distance breakdown only. AB3DMOT's 3D evaluator, with its
own rules, is ``ab3dmot.py``; the file readers here serve both.

Rules (``KittiRules``), applied per frame and class before scoring:

* Ground truth of the class and of its distractor class (Car: Van; Pedestrian: Person /
  Person_sitting) is matched to the class's tracker boxes (Hungarian, similarity >= the match
  threshold). A tracker box matched to a distractor, or to a box more occluded than
  ``max_occlusion`` or more truncated than ``max_truncation``, is removed (neither TP nor FP).
* An unmatched tracker box is removed if it is at most ``min_height`` pixels tall or lies more
  than ``ignore_ioa`` inside a DontCare region.
* Only ground truth of the class itself with occlusion/truncation within the limits is scored.
* Rows with a negative track id are dropped (KITTI marks DontCare with -1).

Files: ``label_02/SSSS.txt`` ground truth and ``SSSS.txt`` results in the KITTI tracking format
(``tracking.io.kitti.read_tracking_file``), a seqmap (``SSSS empty 000000 END``, END exclusive).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from tracking.evaluation.clear import EPS
from tracking.evaluation.sequence import IntArray, SequenceData
from tracking.geometry.iou import ioa2d_paired, iou2d_paired, iou3d_paired
from tracking.geometry.transforms import FloatArray
from tracking.io.kitti import read_tracking_file

log = logging.getLogger(__name__)

# Every object type a KITTI tracking file may hold (lower case; "person" is KITTI's sitting person).
KITTI_TYPES = frozenset(
    {"car", "van", "truck", "pedestrian", "person", "person_sitting", "cyclist", "tram", "misc",
     "dontcare"}
)  # fmt: skip
# Evaluated class -> the gt types that are its distractors.
DISTRACTORS = {"car": ("van",), "pedestrian": ("person", "person_sitting")}
MODES = ("kitti2d", "kitti3d")


class ResultFileError(ValueError):
    """A tracking label/result file that breaks the protocol; names file, line and field."""

    def __init__(self, path: str | Path, line: int | None, problem: str, field: str = "") -> None:
        self.path, self.line, self.field = str(path), line, field
        where = f"{path}:line {line}" if line is not None else str(path)
        what = f" field '{field}':" if field else ""
        super().__init__(f"{where}:{what} {problem}")


@dataclass(frozen=True)
class KittiRules:
    """The per-frame filtering of one protocol (defaults: TrackEval's KITTI 2D)."""

    max_occlusion: int = 2
    max_truncation: int = 0
    min_height: float = 25.0  # pixels; unmatched tracker boxes this small are removed
    ignore_ioa: float = 0.5  # share of a tracker box inside DontCare above which it is removed
    match_threshold: float = 0.5  # similarity of the distractor matching
    use_dontcare: bool = True


@dataclass
class KittiRows:
    """Rows of one tracking file as arrays, with the 1-based line of each row.

    type: (N,) lower-case str; boxes2d: (N, 4) [x1, y1, x2, y2] px; boxes3d: (N, 7) canonical
    [x, y, z, l, w, h, yaw] in the KITTI ground frame (NaN rows where the file has no 3D box);
    score: (N,) float (NaN without a score column).
    """

    path: str
    frame: IntArray
    track_id: IntArray
    type: NDArray[np.str_]
    truncated: FloatArray
    occluded: IntArray
    boxes2d: FloatArray
    boxes3d: FloatArray
    score: FloatArray
    lines: IntArray

    def select(self, mask: NDArray) -> KittiRows:
        return KittiRows(
            self.path, *(getattr(self, k)[mask] for k in list(self.__dataclass_fields__)[1:])
        )


def _data_lines(path: Path) -> IntArray:
    """1-based numbers of the lines that hold a row (blank and '#' lines are skipped)."""
    text = path.read_text(encoding="utf-8", errors="replace").splitlines()
    return np.array(
        [i for i, raw in enumerate(text, 1) if raw.strip() and not raw.strip().startswith("#")],
        dtype=np.int64,
    )


def check_tracking_rows(
    path: str | Path,
    frame: IntArray,
    track_id: IntArray,
    types: NDArray[np.str_],
    lines: IntArray,
    n_frames: int | None,
) -> None:
    """Unknown class (any case), frame outside 0..n_frames-1, a track id twice in a frame within
    one class: ``ResultFileError`` naming file and line."""
    unknown = np.flatnonzero(~np.isin(np.char.lower(types.astype(str)), list(KITTI_TYPES)))
    if len(unknown):
        r = int(unknown[0])
        raise ResultFileError(
            path,
            int(lines[r]),
            f"unknown class '{types[r]}' (known: {sorted(KITTI_TYPES)})",
            "type",
        )
    if n_frames is not None:
        out = np.flatnonzero((frame < 0) | (frame >= n_frames))
        if len(out):
            r = int(out[0])
            raise ResultFileError(
                path,
                int(lines[r]),
                f"frame {frame[r]} outside the sequence's 0..{n_frames - 1}",
                "frame",
            )
    # ids are per class (as trackeval reads them): the same id on a Car and a Pedestrian is fine
    valid = np.flatnonzero(track_id >= 0)
    _, cls = np.unique(np.char.lower(types.astype(str)), return_inverse=True)
    width = int(track_id.max(initial=0)) + 1
    key = (frame[valid] * (int(cls.max(initial=0)) + 1) + cls[valid]) * width + track_id[valid]
    uniq, counts = np.unique(key, return_counts=True)
    if (counts > 1).any():
        rows = valid[np.flatnonzero(key == uniq[counts > 1][0])]
        r = int(rows[1])
        raise ResultFileError(
            path,
            int(lines[r]),
            f"track id {track_id[r]} appears twice in frame {frame[r]} (first at line {lines[rows[0]]})",
            "track_id",
        )


def read_kitti_rows(path: str | Path, n_frames: int | None = None) -> KittiRows:
    """Read a KITTI tracking label/result file and check the protocol's rules.

    Raises ``DataFormatError`` (malformed line) or ``ResultFileError`` (unknown class, frame
    outside 0..n_frames-1, a track id twice in one frame), naming file and line.
    """
    p = Path(path)
    objs = read_tracking_file(p)
    lines = _data_lines(p)
    if len(lines) != len(objs):  # the reader skips the same lines; guard the assumption
        lines = np.arange(1, len(objs) + 1)
    check_tracking_rows(p, objs.frame, objs.track_id, objs.type, lines, n_frames)
    types = np.char.lower(objs.type.astype(str))
    boxes3d = np.full((len(objs), 7), np.nan)
    has3d = objs.has_box3d
    if has3d.any():
        boxes3d[has3d] = objs.select(has3d).boxes3d()
    return KittiRows(
        str(p),
        objs.frame.astype(np.int64),
        objs.track_id.astype(np.int64),
        types,
        objs.truncated.astype(np.float64),
        objs.occluded.astype(np.int64),
        objs.boxes2d.astype(np.float64),
        boxes3d,
        objs.score.astype(np.float64),
        lines,
    )


@dataclass
class ClassFrame:
    """One frame of one class before the rules: gt of the class + distractors, class tracker rows."""

    gt_ids: IntArray
    gt_ignored: NDArray[np.bool_]  # distractor, too occluded or too truncated
    gt_distance: FloatArray
    tracker_ids: IntArray
    tracker_boxes2d: FloatArray
    tracker_scores: FloatArray
    tracker_distance: FloatArray
    similarity: FloatArray  # (G, K)
    tracker_in_dontcare: NDArray[np.bool_]  # (K,) more than ignore_ioa inside a DontCare region


@dataclass
class ClassSequence:
    name: str
    frames: list[ClassFrame] = field(default_factory=list)


def split_by_frame(frames: IntArray, n_frames: int) -> list[IntArray]:
    order = np.argsort(frames, kind="stable")
    bounds = np.searchsorted(frames[order], np.arange(n_frames + 1))
    return [order[bounds[t] : bounds[t + 1]] for t in range(n_frames)]


def _distance(boxes3d: FloatArray) -> FloatArray:
    """Ground-plane distance (m) of box centres from the sensor origin; NaN without a 3D box."""
    return np.hypot(boxes3d[:, 0], boxes3d[:, 1])


def require_3d_boxes(rows: KittiRows, what: str) -> None:
    """3D evaluation needs a 3D box on every row: ``ResultFileError`` naming the first that has
    none (file, line, the h w l fields)."""
    missing = np.flatnonzero(np.isnan(rows.boxes3d).any(axis=1))
    if len(missing):
        r = int(missing[0])
        raise ResultFileError(
            rows.path,
            int(rows.lines[r]),
            f"{what} row has no 3D box (h, w, l must be > 0) for 3D evaluation",
            "h w l",
        )


def class_sequence(
    name: str,
    gt: KittiRows,
    tracker: KittiRows,
    cls: str,
    n_frames: int,
    mode: str,
    rules: KittiRules,
) -> ClassSequence:
    """Per-frame inputs of one class with the similarity of ``mode`` (2D or 3D IoU)."""
    if cls not in DISTRACTORS:
        raise ValueError(
            f"class '{cls}' cannot be evaluated on KITTI (choose from {sorted(DISTRACTORS)})"
        )
    gt_keep = np.isin(gt.type, (cls, *DISTRACTORS[cls])) & (gt.track_id >= 0)
    g_rows = gt.select(gt_keep)
    dc_rows = gt.select(gt.type == "dontcare")
    t_rows = tracker.select((tracker.type == cls) & (tracker.track_id >= 0))
    if mode == "kitti3d":
        require_3d_boxes(g_rows, "ground truth")
        require_3d_boxes(t_rows, "result")
    flat = t_rows.boxes2d[:, 3] - t_rows.boxes2d[:, 1] <= 0
    if len(flat) and flat.all():
        # As in TrackEval and AB3DMOT: unmatched boxes under the height limit are removed, so a
        # result file without 2D boxes has no false positives at all. Say so loudly.
        log.warning(
            "%s: no %s row has a 2D box (x1 y1 x2 y2); unmatched boxes will be ignored instead "
            "of counted as false positives. Write the projected 2D boxes.",
            t_rows.path, cls,
        )  # fmt: skip
    ignored = (
        np.isin(g_rows.type, DISTRACTORS[cls])
        | (g_rows.occluded > rules.max_occlusion)
        # truncation is compared as an integer level, as TrackEval parses it with int()
        | (np.trunc(g_rows.truncated) > rules.max_truncation)
    )
    out = ClassSequence(name)
    g_split = split_by_frame(g_rows.frame, n_frames)
    t_split = split_by_frame(t_rows.frame, n_frames)
    d_split = split_by_frame(dc_rows.frame, n_frames)
    sims = frame_similarities(g_rows, t_rows, g_split, t_split, mode)
    if rules.use_dontcare:
        ignored_area = in_dontcare(t_rows, dc_rows, t_split, d_split, rules.ignore_ioa)
    else:
        ignored_area = [np.zeros(len(i), dtype=bool) for i in t_split]
    g_dist, t_dist = _distance(g_rows.boxes3d), _distance(t_rows.boxes3d)
    for t in range(n_frames):
        gi, ti = g_split[t], t_split[t]
        out.frames.append(
            ClassFrame(
                gt_ids=g_rows.track_id[gi],
                gt_ignored=ignored[gi],
                gt_distance=g_dist[gi],
                tracker_ids=t_rows.track_id[ti],
                tracker_boxes2d=t_rows.boxes2d[ti],
                tracker_scores=t_rows.score[ti],
                tracker_distance=t_dist[ti],
                similarity=sims[t],
                tracker_in_dontcare=ignored_area[t],
            )
        )
    return out


@dataclass
class FramePairs:
    """Every (a, b) row pair that shares a frame, flattened: pair p joins rows ``a[p]``, ``b[p]``;
    frame t's pairs are ``bounds[t]:bounds[t + 1]``, in (``counts_a[t]``, ``counts_b[t]``) order."""

    a: IntArray
    b: IntArray
    bounds: IntArray
    counts_a: IntArray
    counts_b: IntArray

    def per_frame(self, values: NDArray) -> list[NDArray]:
        return [
            values[self.bounds[t] : self.bounds[t + 1]].reshape(self.counts_a[t], self.counts_b[t])
            for t in range(len(self.counts_a))
        ]


def frame_pairs(split_a: list[IntArray], split_b: list[IntArray]) -> FramePairs:
    """All same-frame row pairs of two per-frame row splits, without a Python loop over frames."""
    counts_a = np.array([len(i) for i in split_a], dtype=np.int64)
    counts_b = np.array([len(i) for i in split_b], dtype=np.int64)
    n_pairs = counts_a * counts_b
    bounds = np.concatenate([[0], np.cumsum(n_pairs)])
    frame_of = np.repeat(np.arange(len(split_a)), n_pairs)
    local = np.arange(bounds[-1]) - bounds[frame_of]
    order_a = np.concatenate([*split_a, np.zeros(0, np.int64)])
    order_b = np.concatenate([*split_b, np.zeros(0, np.int64)])
    start_a = np.concatenate([[0], np.cumsum(counts_a)])[frame_of]
    start_b = np.concatenate([[0], np.cumsum(counts_b)])[frame_of]
    width = np.maximum(counts_b[frame_of], 1)
    a = order_a[start_a + local // width]
    b = order_b[start_b + local % width]
    return FramePairs(a, b, bounds, counts_a, counts_b)


def frame_similarities(
    gt: KittiRows, tracker: KittiRows, g_split: list[IntArray], t_split: list[IntArray], mode: str
) -> list[FloatArray]:
    """Per frame the (G_t, K_t) IoU matrix, all frames' pairs computed in one vectorised call."""
    pairs = frame_pairs(g_split, t_split)
    if mode == "kitti3d":
        values = iou3d_paired(gt.boxes3d[pairs.a], tracker.boxes3d[pairs.b])
    else:
        values = iou2d_paired(gt.boxes2d[pairs.a], tracker.boxes2d[pairs.b])
    return pairs.per_frame(values)


def in_dontcare(
    tracker: KittiRows,
    dontcare: KittiRows,
    t_split: list[IntArray],
    d_split: list[IntArray],
    ioa: float,
) -> list[NDArray[np.bool_]]:
    """Per frame, which tracker boxes lie more than ``ioa`` inside some DontCare region."""
    pairs = frame_pairs(t_split, d_split)
    inside = ioa2d_paired(tracker.boxes2d[pairs.a], dontcare.boxes2d[pairs.b]) > ioa + EPS
    return [np.asarray(m.any(axis=1), dtype=bool) for m in pairs.per_frame(inside)]


def apply_rules(
    seq: ClassSequence, rules: KittiRules, tracker_keep: list[NDArray[np.bool_]] | None = None
) -> SequenceData:
    """The scored ``SequenceData`` of one class after the protocol's filtering.

    ``tracker_keep[t]`` optionally drops tracker boxes first (the AB3DMOT score sweep).
    """
    gts, trks, sims, gdist, tdist, tscore = [], [], [], [], [], []
    for t, f in enumerate(seq.frames):
        k_idx = np.arange(len(f.tracker_ids))
        if tracker_keep is not None:
            k_idx = k_idx[tracker_keep[t]]
        boxes = f.tracker_boxes2d[k_idx]
        small = boxes[:, 3] - boxes[:, 1] <= rules.min_height + EPS
        droppable = small | f.tracker_in_dontcare[k_idx]
        remove = np.zeros(len(k_idx), dtype=bool)
        # The matching only matters when it can remove something: skip it otherwise.
        if len(f.gt_ids) and len(k_idx) and (f.gt_ignored.any() or droppable.any()):
            sim = f.similarity[:, k_idx]
            match = np.where(sim < rules.match_threshold - EPS, 0.0, sim)
            rows, cols = linear_sum_assignment(-match)
            ok = match[rows, cols] > EPS
            rows, cols = rows[ok], cols[ok]
            unmatched = np.ones(len(k_idx), dtype=bool)
            unmatched[cols] = False
            remove[cols[f.gt_ignored[rows]]] = True
            remove |= unmatched & droppable
        else:
            remove |= droppable
        kept = k_idx[~remove]
        g_keep = ~f.gt_ignored
        gts.append(f.gt_ids[g_keep])
        trks.append(f.tracker_ids[kept])
        sims.append(f.similarity[np.ix_(g_keep, kept)])
        gdist.append(f.gt_distance[g_keep])
        tdist.append(f.tracker_distance[kept])
        tscore.append(f.tracker_scores[kept])
    return SequenceData(
        gts,
        trks,
        sims,
        name=seq.name,
        gt_distance=gdist,
        tracker_distance=tdist,
        tracker_scores=tscore,
    ).validated()
