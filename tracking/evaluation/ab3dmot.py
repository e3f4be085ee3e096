"""AB3DMOT's KITTI 3D MOT evaluator (Weng et al., IROS 2020; ``scripts/KITTI/evaluate.py``, the
KITTI devkit's CLEAR counting with a score sweep), re-implemented from its rules.

``ab3dmot_evaluate`` gives every number that evaluator prints, as fractions and counts exactly as
it prints them (``tests/test_eval_ab3dmot_oracle.py`` pins them on the train split). The rules,
per class (Car loads Car + Van rows, Pedestrian loads Pedestrian + Person_sitting rows; the second
type of each pair is the class's *neighbour*):

* Similarity: rotated 3D IoU (``iou="3d"``, threshold 0.25) or 2D image-box IoU (``"2d"``, 0.5).
  Per frame, gt and tracker boxes are paired by a minimum-cost assignment on 1 - IoU where a pair
  with 1 - IoU > 1 - threshold costs ``GATE_COST`` (such a pair is a miss).
* A gt box is *ignorable* when occluded > 2, truncated > 0 (integer levels) or of the neighbour
  type: matched it is an ignored TP, unmatched an ignored FN. There is no height limit on gt.
* An unmatched tracker box is ignored (not an FP) when it is of the neighbour type, at most 25 px
  tall, or more than half of its 2D box lies inside one DontCare box (2D even in 3D mode), unless
  it was matched in any earlier pass of the sweep (the evaluator's boxes keep a "valid" flag).
* Printed TP counts ignored TPs too; Recall = TP / (TP + FN), MOTP = summed IoU / TP;
  MOTA = 1 - (FN + FP + IDS) / n_gt with n_gt the non-ignorable gt boxes.
* IDS, FRAG and MT/PT/ML come from each gt track's per-frame matched tracker id (the devkit's
  state machine, ``_trajectory_counts``).
* Each box's score is replaced by its track's mean score (per sequence). The first pass keeps
  every track; the thresholds are the scores of its true positives at which recall reaches
  1/40, 2/40, ... (``recall_thresholds``); each later pass drops the tracks whose mean is below
  its threshold. sAMOTA / AMOTA / AMOTP are the sums of sMOTA_r / MOTA_r / MOTP_r over the
  reached points divided by 40. The "best" block is the pass at the threshold of the highest MOTA
  (first wins a tie; none above 0: no threshold).
* Frames per sequence: the seqmap's END - FIRST + 1 (one more than the labelled frames); FAR and
  MODP divide by that total.
* The evaluator re-averages the already-averaged scores in every pass, with a plain left-to-right
  float sum; that moves a track's mean by an ulp now and then, which decides ties with the
  threshold it defines. ``_reaverage`` repeats it.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from tracking.evaluation.kitti import (
    KittiRows,
    frame_pairs,
    require_3d_boxes,
    split_by_frame,
)
from tracking.evaluation.sequence import IntArray
from tracking.geometry.iou import iou3d_paired
from tracking.geometry.transforms import FloatArray

log = logging.getLogger(__name__)

N_RECALL_POINTS = 40  # the evaluator's num_sample_pts - 1
FIRST_PASS_THRESHOLD = -10000.0  # its default threshold (tracks with a lower mean never count)
GATE_COST = 1e9  # cost of a pair below the IoU threshold
NEIGHBOUR = {"car": "van", "pedestrian": "person_sitting"}
MAX_OCCLUSION = 2
MAX_TRUNCATION = 0
MIN_HEIGHT = 25.0  # px; unmatched tracker boxes this small (or smaller) are ignored
DONTCARE_IOA = 0.5
DEFAULT_THRESHOLD = {"3d": 0.25, "2d": 0.5}
IOU_KINDS = tuple(DEFAULT_THRESHOLD)

SUMMARY_KEYS = (
    "sAMOTA", "AMOTA", "AMOTP", "MOTA", "MOTP", "MOTAL", "MODA", "MODP", "Recall", "Precision",
    "F1", "FAR", "MT", "PT", "ML", "TP", "Ignored_TP", "FP", "FN", "Ignored_FN", "IDS", "FRAG",
    "GT_Objects_Total", "Ignored_GT_Objects", "GT_Trajectories", "Tracker_Objects_Total",
    "Ignored_Tracker_Objects", "Tracker_Trajectories",
)  # fmt: skip
CURVE_KEYS = (
    "threshold", "recall_point", "sMOTA", "MOTA", "MOTP", "MT", "ML", "IDS", "FRAG", "F1", "Prec",
    "Recall", "FAR", "TP", "FP", "FN",
)  # fmt: skip
COUNT_KEYS = frozenset(
    {"TP", "Ignored_TP", "FP", "FN", "Ignored_FN", "IDS", "FRAG", "GT_Objects_Total",
     "Ignored_GT_Objects", "GT_Trajectories", "Tracker_Objects_Total", "Ignored_Tracker_Objects",
     "Tracker_Trajectories"}
)  # fmt: skip


# ---------------------------------------------------------------------------- inputs


@dataclass
class DevkitSequence:
    """One sequence of one class as the evaluator loads it.

    gt_*: (G,) rows of the class and its neighbour, sorted by frame (file order within a frame);
    trk_*: (K,) tracker rows likewise; costs[t]: (G_t, K_t) 1 - IoU of frame t's rows
    ``gt_rows[t]`` x ``trk_rows[t]``; trk_score: raw score (-1 where the file has none).
    """

    name: str
    n_frames: int  # END - FIRST + 1, as the evaluator counts
    gt_frame: IntArray
    gt_id: IntArray
    gt_ignorable: NDArray[np.bool_]
    trk_frame: IntArray
    trk_id: IntArray
    trk_droppable: NDArray[np.bool_]  # neighbour type, too small or inside DontCare
    trk_score: FloatArray
    gt_rows: list[IntArray]
    trk_rows: list[IntArray]
    costs: list[FloatArray]


def devkit_iou2d(a: FloatArray, b: FloatArray) -> FloatArray:
    """(P,) IoU of row-paired xyxy boxes, with the devkit's arithmetic (0 unless both overlaps > 0)."""
    w = np.minimum(a[:, 2], b[:, 2]) - np.maximum(a[:, 0], b[:, 0])
    h = np.minimum(a[:, 3], b[:, 3]) - np.maximum(a[:, 1], b[:, 1])
    inter = w * h
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    hit = (w > 0) & (h > 0)
    out = np.zeros(len(a))
    out[hit] = inter[hit] / (area_a[hit] + area_b[hit] - inter[hit])
    return out


def devkit_ioa2d(a: FloatArray, regions: FloatArray) -> FloatArray:
    """(P,) share of box ``a[p]``'s own area inside ``regions[p]`` (devkit arithmetic)."""
    w = np.minimum(a[:, 2], regions[:, 2]) - np.maximum(a[:, 0], regions[:, 0])
    h = np.minimum(a[:, 3], regions[:, 3]) - np.maximum(a[:, 1], regions[:, 1])
    hit = (w > 0) & (h > 0)
    out = np.zeros(len(a))
    out[hit] = (w * h)[hit] / ((a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1]))[hit]
    return out


def _iou3d_near(a: FloatArray, b: FloatArray) -> FloatArray:
    """``iou3d_paired`` computed only where the footprints' enclosing circles meet (else 0)."""
    reach = (np.hypot(a[:, 3], a[:, 4]) + np.hypot(b[:, 3], b[:, 4])) / 2
    near = np.hypot(a[:, 0] - b[:, 0], a[:, 1] - b[:, 1]) <= reach * (1 + 1e-9) + 1e-9
    out = np.zeros(len(a))
    out[near] = iou3d_paired(a[near], b[near])
    return out


def _by_frame(rows: KittiRows) -> KittiRows:
    return rows.select(np.argsort(rows.frame, kind="stable"))


def devkit_sequence(
    name: str, gt: KittiRows, tracker: KittiRows, cls: str, n_frames: int, iou: str = "3d"
) -> DevkitSequence:
    """The evaluator's view of one sequence for ``cls`` ("car" / "pedestrian").

    ``n_frames`` is the evaluator's frame count (END - FIRST + 1). ``iou`` picks 3D or 2D IoU.
    """
    if cls not in NEIGHBOUR:
        raise ValueError(f"class '{cls}' has no AB3DMOT protocol (choose from {sorted(NEIGHBOUR)})")
    if iou not in IOU_KINDS:
        raise ValueError(f"iou '{iou}' is not one of {IOU_KINDS}")
    types = (cls, NEIGHBOUR[cls])
    g = _by_frame(gt.select(np.isin(gt.type, types) & (gt.track_id != -1)))
    dc = _by_frame(gt.select(gt.type == "dontcare"))
    stray = int(np.sum(tracker.type == "dontcare"))
    if stray:
        log.warning("%s: %d DontCare rows in a result file are skipped", tracker.path, stray)
    t = _by_frame(tracker.select(np.isin(tracker.type, types) & (tracker.track_id != -1)))
    if iou == "3d":
        require_3d_boxes(g, "ground truth")
        require_3d_boxes(t, "result")
    if len(t.frame) and (t.boxes2d[:, 3] - t.boxes2d[:, 1] <= 0).all():
        log.warning(
            "%s: no %s row has a 2D box (x1 y1 x2 y2); unmatched boxes will be ignored instead "
            "of counted as false positives. Write the projected 2D boxes.",
            t.path, cls,
        )  # fmt: skip
    g_split = split_by_frame(g.frame, n_frames)
    t_split = split_by_frame(t.frame, n_frames)
    pairs = frame_pairs(g_split, t_split)
    if iou == "3d":
        sim = _iou3d_near(g.boxes3d[pairs.a], t.boxes3d[pairs.b])
    else:
        sim = devkit_iou2d(g.boxes2d[pairs.a], t.boxes2d[pairs.b])
    dc_pairs = frame_pairs(t_split, split_by_frame(dc.frame, n_frames))
    inside = devkit_ioa2d(t.boxes2d[dc_pairs.a], dc.boxes2d[dc_pairs.b]) > DONTCARE_IOA
    in_dc = np.zeros(len(t.frame), dtype=bool)
    in_dc[dc_pairs.a[inside]] = True
    height = np.abs(t.boxes2d[:, 1] - t.boxes2d[:, 3])
    return DevkitSequence(
        name=name,
        n_frames=n_frames,
        gt_frame=g.frame,
        gt_id=g.track_id,
        gt_ignorable=(g.occluded > MAX_OCCLUSION)
        | (np.trunc(g.truncated) > MAX_TRUNCATION)
        | (g.type == NEIGHBOUR[cls]),
        trk_frame=t.frame,
        trk_id=t.track_id,
        trk_droppable=(t.type == NEIGHBOUR[cls]) | (height <= MIN_HEIGHT) | in_dc,
        trk_score=np.where(np.isnan(t.score), -1.0, t.score),
        gt_rows=g_split,
        trk_rows=t_split,
        costs=pairs.per_frame(1.0 - sim),
    )


# ---------------------------------------------------------------------------- one pass


@dataclass
class Counts:
    """What one pass counts, summed over sequences (names as the evaluator prints them)."""

    tp: int = 0  # matched pairs, ignored TPs included
    itp: int = 0
    fn: int = 0
    ifn: int = 0
    fp: int = 0
    n_gt: int = 0  # non-ignorable gt boxes
    n_igt: int = 0
    n_tr: int = 0  # tracker boxes left by the threshold
    n_itr: int = 0
    ids: int = 0
    frag: int = 0
    mt: int = 0
    pt: int = 0
    ml: int = 0
    n_traj: int = 0
    n_ignored_traj: int = 0
    n_trk_traj: int = 0
    iou_sum: float = 0.0  # over every TP (MOTP)
    modp_sum: float = 0.0  # over frames (MODP)
    n_frames: int = 0

    def __add__(self, o: Counts) -> Counts:
        return Counts(*(getattr(self, k) + getattr(o, k) for k in self.__dataclass_fields__))


@dataclass
class _SeqState:
    """The evaluator's state for one sequence that carries from pass to pass."""

    track: IntArray  # (K,) index of each box's track in ``track_len``
    track_len: IntArray
    score: FloatArray  # (K,) current (re-)averaged score
    kept: NDArray[np.bool_] | None = None
    gt_match: IntArray = field(default_factory=lambda: np.zeros(0, np.int64))  # box or -1
    gt_iou: FloatArray = field(default_factory=lambda: np.zeros(0))
    valid: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, bool))
    settled: bool = False  # re-averaging no longer changes the scores


def _track_means(seq: DevkitSequence) -> tuple[IntArray, IntArray, FloatArray]:
    """Per box its track index, per track its length and its score mean summed left to right."""
    _, track, length = np.unique(seq.trk_id, return_inverse=True, return_counts=True)
    sums = [0.0] * len(length)
    for k, s in zip(track.tolist(), seq.trk_score.tolist(), strict=True):
        sums[k] += s  # plain sequential float sum, in frame/file order, as the evaluator's sum()
    return track, length, (np.array(sums) / length)[track] if len(length) else np.zeros(0)


def _reaverage(track_value: FloatArray, length: IntArray) -> FloatArray:
    """Mean of ``length`` copies of each value, summed left to right (the evaluator's re-average)."""
    acc = track_value.copy()
    for i in range(1, int(length.max(initial=1))):
        more = length > i
        acc[more] += track_value[more]
    return acc / length


def _init_state(seq: DevkitSequence) -> _SeqState:
    track, length, score = _track_means(seq)
    return _SeqState(
        track=track,
        track_len=length,
        score=score,
        gt_match=np.full(len(seq.gt_id), -1, np.int64),
        gt_iou=np.zeros(len(seq.gt_id)),
        valid=np.zeros(len(seq.trk_id), dtype=bool),
    )


def _next_scores(state: _SeqState) -> None:
    if not len(state.track_len) or state.settled:
        return
    per_track = np.zeros(len(state.track_len))
    per_track[state.track] = state.score  # every box of a track holds the same mean by now
    new = _reaverage(per_track, state.track_len)
    state.settled = bool(np.array_equal(new, per_track))  # a fixed point stays one
    state.score = new[state.track]


def _match(seq: DevkitSequence, state: _SeqState, threshold: float, iou_threshold: float) -> None:
    """Re-assign the frames whose kept tracker boxes changed since the last pass."""
    kept = ~(state.score < threshold)
    if state.kept is None:
        frames = range(seq.n_frames)
    else:
        frames = np.unique(seq.trk_frame[kept != state.kept]).tolist()
    gate = 1.0 - iou_threshold
    for t in frames:
        g_rows, t_rows = seq.gt_rows[t], seq.trk_rows[t]
        state.gt_match[g_rows] = -1
        cols = np.flatnonzero(kept[t_rows])
        if not len(g_rows) or not len(cols):
            continue
        cost = seq.costs[t][:, cols]
        allowed = cost <= gate
        if not allowed.any():
            continue
        r, c = linear_sum_assignment(np.where(allowed, cost, GATE_COST))
        ok = allowed[r, c]
        r, c = r[ok], c[ok]
        state.gt_match[g_rows[r]] = t_rows[cols[c]]
        state.gt_iou[g_rows[r]] = 1.0 - cost[r, c]
    state.kept = kept
    state.valid[state.gt_match[state.gt_match >= 0]] = True


def _trajectory_counts(
    gt_id: IntArray, matched_id: IntArray, ignored: NDArray[np.bool_]
) -> tuple[int, ...]:
    """(IDS, FRAG, MT, PT, ML, n_traj, n_all_ignored) of the gt tracks, devkit rules.

    Per gt track (its boxes in frame order), ``matched_id`` is the matched tracker id or -1. The
    devkit walks the track keeping ``last`` = the latest matched id since the last ignored box
    (-1 after an ignored box; the first box always sets it). At box f >= 1 that is not ignored:
    an ID switch when last, id[f-1] and id[f] are all matched and last != id[f]; a fragmentation
    when id[f-1] != id[f], last and id[f] are matched and id[f+1] is matched or f is the last
    box (there without the condition on ``last``). Tracked boxes: the first box if matched, plus
    the matched non-ignored ones after it; MT above 80 %, ML below 20 % of the non-ignored boxes
    (and every never-matched track); tracks that are ignored throughout are left out.
    """
    if not len(gt_id):
        return (0, 0, 0, 0, 0, 0, 0)
    order = np.lexsort((np.arange(len(gt_id)), gt_id))  # stable: frame order within a track
    gid, v, ign = gt_id[order], matched_id[order], ignored[order]
    n = len(gid)
    pos = np.arange(n)
    start = np.r_[True, gid[1:] != gid[:-1]]
    starts = np.flatnonzero(start)
    group = np.cumsum(start) - 1
    end = np.r_[start[1:], True]  # last box of its track
    hit = v != -1
    # the walk's events: the first box (its id), an ignored box (-1), a matched box (its id)
    event = start | ign | hit
    event_value = np.where(start, v, np.where(ign, -1, v))
    last_event = np.maximum.accumulate(np.where(event, pos, -1))
    last = np.full(n, -1, np.int64)
    last[1:] = event_value[last_event[:-1]]  # the walk's `last` before box f
    prev = np.r_[-1, v[:-1]]
    nxt = np.r_[v[1:], -1]
    inner = ~start & ~ign
    ids = inner & (last != v) & (last != -1) & hit & (prev != -1)
    frag_mid = inner & ~end & (prev != v) & (last != -1) & hit & (nxt != -1)
    frag_end = inner & end & (prev != v) & hit
    n_groups = len(starts)
    all_ign = np.bincount(group, weights=~ign, minlength=n_groups) == 0
    never = np.bincount(group, weights=hit, minlength=n_groups) == 0
    tracked = (v[starts] >= 0).astype(np.int64) + np.bincount(
        group, weights=inner & hit, minlength=n_groups
    ).astype(np.int64)
    n_seen = np.bincount(group, weights=~ign, minlength=n_groups)
    scored = ~all_ign & ~never
    ratio = tracked[scored] / n_seen[scored]
    mt = int(np.sum(ratio > 0.8))
    ml = int(np.sum(ratio < 0.2)) + int(np.sum(~all_ign & never))
    pt = int(np.sum((ratio >= 0.2) & (ratio <= 0.8)))
    # counts only from tracks that are scored (all-ignored/never-matched tracks add none anyway)
    keep = scored[group]
    return (
        int(np.sum(ids & keep)),
        int(np.sum((frag_mid | frag_end) & keep)),
        mt,
        pt,
        ml,
        n_groups,
        int(all_ign.sum()),
    )


def _count(seq: DevkitSequence, state: _SeqState) -> Counts:
    m = state.gt_match >= 0
    ign = seq.gt_ignorable
    assert state.kept is not None
    n_tr = int(state.kept.sum())
    n_itr = int(np.sum(state.kept & ~state.valid & seq.trk_droppable))
    tp = int(m.sum())
    good = m & ~ign
    per_frame_iou = np.bincount(seq.gt_frame[good], state.gt_iou[good], minlength=seq.n_frames)
    per_frame_tp = np.bincount(seq.gt_frame[good], minlength=seq.n_frames)
    modp = np.where(per_frame_tp > 0, per_frame_iou / np.maximum(per_frame_tp, 1), 1.0)
    matched_id = np.where(m, seq.trk_id[np.maximum(state.gt_match, 0)], -1)
    ids, frag, mt, pt, ml, n_traj, n_ign_traj = _trajectory_counts(seq.gt_id, matched_id, ign)
    return Counts(
        tp=tp,
        itp=int(np.sum(m & ign)),
        fn=int(np.sum(~m & ~ign)),
        ifn=int(np.sum(~m & ign)),
        fp=n_tr - tp - n_itr,
        n_gt=int(np.sum(~ign)),
        n_igt=int(ign.sum()),
        n_tr=n_tr,
        n_itr=n_itr,
        ids=ids,
        frag=frag,
        mt=mt,
        pt=pt,
        ml=ml,
        n_traj=n_traj,
        n_ignored_traj=n_ign_traj,
        n_trk_traj=len(state.track_len),
        iou_sum=float(state.gt_iou[m].sum()),
        modp_sum=float(modp.sum()),
        n_frames=seq.n_frames,
    )


def pass_metrics(c: Counts, recall_point: float = 1.0) -> dict[str, float]:
    """The evaluator's numbers from one pass's counts (fractions; MOTA -inf without gt)."""
    if c.fp + c.tp == 0 or c.tp + c.fn == 0:
        recall = precision = 0.0
    else:
        recall, precision = c.tp / float(c.tp + c.fn), c.tp / float(c.fp + c.tp)
    f1 = 0.0 if recall + precision == 0 else 2.0 * precision * recall / (precision + recall)
    if c.n_gt == 0:
        mota = moda = smota = motal = -math.inf
    else:
        mota = 1 - (c.fn + c.fp + c.ids) / float(c.n_gt)
        moda = 1 - (c.fn + c.fp) / float(c.n_gt)
        smota = min(
            1.0,
            max(
                0.0,
                1
                - (c.fn + c.fp + c.ids - (1 - recall_point) * c.n_gt)
                / float(recall_point * c.n_gt),
            ),
        )
        motal = mota if c.ids == 0 else 1 - (c.fn + c.fp + math.log10(c.ids)) / float(c.n_gt)
    n_traj = c.n_traj - c.n_ignored_traj
    return {
        "sMOTA": smota,
        "MOTA": mota,
        "MOTP": c.iou_sum / float(c.tp) if c.tp else 0.0,
        "MOTAL": motal,
        "MODA": moda,
        "MODP": c.modp_sum / float(c.n_frames),
        "Recall": recall,
        "Precision": precision,
        "F1": f1,
        "FAR": c.fp / float(c.n_frames),
        "MT": c.mt / float(n_traj) if n_traj else 0.0,
        "PT": c.pt / float(n_traj) if n_traj else 0.0,
        "ML": c.ml / float(n_traj) if n_traj else 0.0,
        "TP": c.tp,
        "Ignored_TP": c.itp,
        "FP": c.fp,
        "FN": c.fn,
        "Ignored_FN": c.ifn,
        "IDS": c.ids,
        "FRAG": c.frag,
        "GT_Objects_Total": c.n_gt + c.n_igt,
        "Ignored_GT_Objects": c.n_igt,
        "GT_Trajectories": c.n_traj,
        "Tracker_Objects_Total": c.n_tr,
        "Ignored_Tracker_Objects": c.n_itr,
        "Tracker_Trajectories": c.n_trk_traj,
    }


# ---------------------------------------------------------------------------- the sweep


def recall_thresholds(
    tp_scores: FloatArray, n_gt: int, n_points: int = N_RECALL_POINTS
) -> tuple[list[float], list[float]]:
    """Score thresholds (descending) and the nominal recall of each: 1/n, 2/n, ... as reached."""
    scores = np.sort(np.asarray(tp_scores, dtype=np.float64))[::-1]
    thresholds, recalls = [], []
    target = 0.0
    last = len(scores) - 1
    for i, s in enumerate(scores.tolist()):
        here = (i + 1) / n_gt
        nxt = (i + 2) / n_gt if i < last else here
        # move on while the next box gets closer to the target recall than this one
        if i < last and (nxt - target) < (target - here):
            continue
        thresholds.append(s)
        recalls.append(target)
        target += 1.0 / n_points
    return thresholds[1:], recalls[1:]  # the first point is recall 0


@dataclass
class Ab3dmotResult:
    """``summary``: SUMMARY_KEYS (fractions, counts); ``curve``: one CURVE_KEYS row per reached
    recall point; ``best_threshold``: the score threshold of the summary's pass."""

    summary: dict[str, float]
    curve: list[dict[str, float]]
    best_threshold: float


@dataclass(frozen=True)
class EvaluatorQuirks:
    """Two behaviours of the evaluator's code that its description does not call for; both on by
    default because its printed numbers depend on them (the oracle test fails without either)."""

    # re-average the already averaged track scores in every pass (ulp drift decides threshold ties)
    reaverage_each_pass: bool = True
    # a tracker box matched in any earlier pass is never ignored again (as neighbour/small/DontCare)
    sticky_matched: bool = True


class _Sweep:
    def __init__(
        self, seqs: Sequence[DevkitSequence], iou_threshold: float, quirks: EvaluatorQuirks
    ) -> None:
        self.seqs = list(seqs)
        self.states = [_init_state(s) for s in self.seqs]
        self.iou_threshold = iou_threshold
        self.quirks = quirks
        self.passes = 0

    def run(self, threshold: float) -> Counts:
        total = Counts()
        for seq, state in zip(self.seqs, self.states, strict=True):
            if self.passes and self.quirks.reaverage_each_pass:
                _next_scores(state)
            if not self.quirks.sticky_matched:
                state.valid[:] = False
            _match(seq, state, threshold, self.iou_threshold)
            total = total + _count(seq, state)
        self.passes += 1
        return total

    def tp_scores(self) -> FloatArray:
        parts = [st.score[st.gt_match[st.gt_match >= 0]] for st in self.states]
        return np.concatenate([np.zeros(0), *parts])


def ab3dmot_evaluate(
    seqs: Sequence[DevkitSequence],
    iou_threshold: float,
    quirks: EvaluatorQuirks = EvaluatorQuirks(),
) -> Ab3dmotResult:
    """Every number AB3DMOT's evaluator prints for one class (see the module docstring)."""
    sweep = _Sweep(seqs, iou_threshold, quirks)
    first = sweep.run(FIRST_PASS_THRESHOLD)
    scores = sweep.tp_scores()
    n_gt = first.tp + first.fn
    thresholds, recalls = recall_thresholds(scores, n_gt) if n_gt else ([], [])
    curve: list[dict[str, float]] = []
    best_mota, best_threshold = 0.0, FIRST_PASS_THRESHOLD
    s_sum = m_sum = p_sum = 0.0
    for thr, r in zip(thresholds, recalls, strict=True):
        m = pass_metrics(sweep.run(thr), r)
        s_sum += m["sMOTA"]
        m_sum += m["MOTA"]
        p_sum += m["MOTP"]
        if m["MOTA"] > best_mota:
            best_mota, best_threshold = m["MOTA"], thr
        row = {"threshold": thr, "recall_point": r, "Prec": m["Precision"]}
        curve.append({k: row[k] if k in row else m[k] for k in CURVE_KEYS})
    summary = pass_metrics(sweep.run(best_threshold))
    del summary["sMOTA"]
    n = float(N_RECALL_POINTS)
    summary = {"sAMOTA": s_sum / n, "AMOTA": m_sum / n, "AMOTP": p_sum / n, **summary}
    return Ab3dmotResult(summary, curve, best_threshold)


# ---------------------------------------------------------------------------- files


def load_devkit_sequences(
    gt_dir: str | Path,
    results_dir: str | Path,
    seqmap: str | Path,
    classes: Sequence[str],
    iou: str = "3d",
) -> dict[str, list[DevkitSequence]]:
    """Read every sequence of ``seqmap`` once; the evaluator's per-class view of each."""
    from tracking.evaluation.benchmark import label_dir
    from tracking.evaluation.kitti import read_kitti_rows
    from tracking.io.kitti import read_seqmap

    labels, results = label_dir(gt_dir), Path(results_dir)
    out: dict[str, list[DevkitSequence]] = {c: [] for c in classes}
    for entry in read_seqmap(seqmap):
        gt = read_kitti_rows(labels / f"{entry.name}.txt", entry.n_frames)
        res_path = results / f"{entry.name}.txt"
        if not res_path.is_file():
            raise FileNotFoundError(f"result file for sequence {entry.name} not found: {res_path}")
        trk = read_kitti_rows(res_path, entry.n_frames)
        n_devkit = entry.end_frame - entry.first_frame + 1
        for c in classes:
            out[c].append(devkit_sequence(entry.name, gt, trk, c, n_devkit, iou))
    return out


def evaluate_ab3dmot(
    gt_dir: str | Path,
    results_dir: str | Path,
    seqmap: str | Path,
    classes: Sequence[str] = ("car", "pedestrian"),
    threshold: float | None = None,
    iou: str = "3d",
) -> dict[str, Ab3dmotResult]:
    """AB3DMOT's evaluator on a KITTI layout, per class; ``threshold`` defaults to 0.25 (3D IoU)
    or 0.5 (2D IoU), as in ``evaluate.py <name> 1 3D|2D <threshold>``."""
    classes = [c.lower() for c in classes]
    thr = DEFAULT_THRESHOLD.get(iou, 0.0) if threshold is None else threshold
    per_class = load_devkit_sequences(gt_dir, results_dir, seqmap, classes, iou)
    return {c: ab3dmot_evaluate(per_class[c], thr) for c in classes}


# Names the kitti3d mode printed before it followed the evaluator (scripts/tune_kitti.py reads them).
LEGACY_ALIASES = {
    "MOTA@best": "MOTA", "MOTP@best": "MOTP", "IDSW@best": "IDS", "Frag@best": "FRAG",
    "CLR_FP@best": "FP", "CLR_FN@best": "FN",
}  # fmt: skip


def _percent(row: dict[str, float]) -> dict[str, float]:
    keep = COUNT_KEYS | {"FAR", "threshold", "recall_point"}
    return {k: v if k in keep else 100.0 * v for k, v in row.items()}


def kitti3d_metrics(result: Ab3dmotResult, curve: bool = False) -> dict:
    """One class's result in the project's units (ratios in percent; counts, FAR and thresholds
    as they are), with ``best_threshold``, the legacy ``@best`` names and optionally the curve."""
    out: dict = _percent(result.summary)
    out["best_threshold"] = result.best_threshold
    out.update({alias: out[key] for alias, key in LEGACY_ALIASES.items()})
    if curve:
        out["recall_curve"] = [_percent(row) for row in result.curve]
    return out
