"""CLEAR-MOT (Bernardin & Stiefelhagen 2008) with MT/PT/ML (Li et al. 2009) and Frag.

Matching per frame as TrackEval defines it (so numbers agree with the KITTI / MOT leaderboards):
a Hungarian assignment on similarity >= threshold that first keeps the pairs of the previous
frame (a bonus of 1000 per continued pair) and then maximises the summed similarity. An ID switch
is a ground-truth track matched to a tracker id other than the one it last had (any number of
frames ago); a fragmentation is every re-start of a ground-truth track's matched run after the
first. As in TrackEval, a frame with no ground truth or no tracker boxes neither breaks nor
continues the "previous frame" used for the matching bonus and Frag.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, fields

import numpy as np
from scipy.optimize import linear_sum_assignment

from tracking.evaluation.sequence import IntArray, SequenceData

# Below this a similarity is treated as equal to a threshold (TrackEval uses float eps too).
EPS = float(np.finfo(float).eps)
# Bonus making the assignment keep last frame's pairs before it maximises similarity.
_CONTINUITY_BONUS = 1000.0


@dataclass
class FrameMatch:
    """Matches of one frame: ``rows``/``cols`` index the frame's gt / tracker boxes."""

    t: int
    rows: IntArray
    cols: IntArray
    is_idsw: np.ndarray  # (M,) bool, per match


def clear_matches(seq: SequenceData, threshold: float) -> Iterator[FrameMatch]:
    """The CLEAR matches of every frame with gt and tracker boxes, in frame order."""
    last_tracker = np.full(seq.n_gt_ids, -1, dtype=np.int64)  # for IDSW: last ever match
    prev_frame = np.full(seq.n_gt_ids, -1, dtype=np.int64)  # for the bonus and Frag
    for t in range(seq.n_frames):
        g, k = seq.gt_index[t], seq.tracker_index[t]
        if len(g) == 0 or len(k) == 0:
            continue
        sim = seq.similarity[t]
        score = sim + _CONTINUITY_BONUS * (prev_frame[g][:, None] == k[None, :])
        score[sim < threshold - EPS] = 0.0
        rows, cols = linear_sum_assignment(-score)
        keep = score[rows, cols] > EPS
        rows, cols = rows[keep], cols[keep]
        matched_gt, matched_trk = g[rows], k[cols]
        before = last_tracker[matched_gt]
        is_idsw = (before >= 0) & (before != matched_trk)
        last_tracker[matched_gt] = matched_trk
        prev_frame[:] = -1
        prev_frame[matched_gt] = matched_trk
        yield FrameMatch(t, rows, cols, is_idsw)


@dataclass
class ClearCounts:
    """Summable CLEAR counts of one or more sequences."""

    tp: int = 0
    fn: int = 0
    fp: int = 0
    idsw: int = 0
    frag: int = 0
    mt: int = 0
    pt: int = 0
    ml: int = 0
    frames: int = 0
    motp_sum: float = 0.0

    def __add__(self, other: ClearCounts) -> ClearCounts:
        return ClearCounts(
            **{f.name: getattr(self, f.name) + getattr(other, f.name) for f in fields(self)}
        )


def clear_counts(seq: SequenceData, threshold: float = 0.5) -> ClearCounts:
    """CLEAR counts of a validated sequence at a similarity threshold."""
    out = ClearCounts(frames=seq.n_frames)
    n_gt, n_trk = seq.n_gt_dets, seq.n_tracker_dets
    if n_trk == 0 or n_gt == 0:
        out.fn, out.fp = n_gt, n_trk
        out.ml = seq.n_gt_ids
        return out
    present = np.zeros(seq.n_gt_ids)
    matched = np.zeros(seq.n_gt_ids)
    starts = np.zeros(seq.n_gt_ids)
    tracked_before = np.zeros(seq.n_gt_ids, dtype=bool)
    for g in seq.gt_index:
        present[g] += 1
    for m in clear_matches(seq, threshold):
        g = seq.gt_index[m.t]
        now = np.zeros(seq.n_gt_ids, dtype=bool)
        now[g[m.rows]] = True
        starts += now & ~tracked_before
        tracked_before = now
        matched[g[m.rows]] += 1
        out.tp += len(m.rows)
        out.idsw += int(m.is_idsw.sum())
        out.motp_sum += float(seq.similarity[m.t][m.rows, m.cols].sum())
    out.fn = n_gt - out.tp
    out.fp = n_trk - out.tp
    ratio = matched[present > 0] / present[present > 0]
    out.mt = int((ratio > 0.8).sum())
    out.pt = int((ratio >= 0.2).sum()) - out.mt
    out.ml = seq.n_gt_ids - out.mt - out.pt
    out.frag = int((starts[starts > 0] - 1).sum())
    return out


def clear_metrics(c: ClearCounts) -> dict[str, float]:
    """MOTA, MOTP, MODA, sMOTA, recall/precision, MT/PT/ML and their ratios, from counts."""
    n_gt = max(1.0, c.tp + c.fn)
    n_ids = max(1.0, c.mt + c.pt + c.ml)
    return {
        "MOTA": (c.tp - c.fp - c.idsw) / n_gt,
        "MOTP": c.motp_sum / max(1.0, c.tp),
        "MODA": (c.tp - c.fp) / n_gt,
        "sMOTA": (c.motp_sum - c.fp - c.idsw) / n_gt,
        "CLR_Re": c.tp / n_gt,
        "CLR_Pr": c.tp / max(1.0, c.tp + c.fp),
        "MTR": c.mt / n_ids,
        "PTR": c.pt / n_ids,
        "MLR": c.ml / n_ids,
        "CLR_TP": c.tp,
        "CLR_FN": c.fn,
        "CLR_FP": c.fp,
        "IDSW": c.idsw,
        "Frag": c.frag,
        "MT": c.mt,
        "PT": c.pt,
        "ML": c.ml,
        "FP_per_frame": c.fp / max(1.0, c.frames),
    }
