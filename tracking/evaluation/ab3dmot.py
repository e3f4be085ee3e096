"""AB3DMOT's KITTI 3D MOT protocol (Weng et al., IROS 2020): score sweeps over recall.

* Every tracker box takes the mean score of its track (per sequence); the sweep drops whole
  tracks whose mean is below a threshold, as AB3DMOT's evaluator does.
* The thresholds are the track scores of the true positives at which recall (over all gt boxes)
  reaches 1/40, 2/40, ... (``recall_thresholds``, AB3DMOT's ``getThresholds``).
* At recall point r: sMOTA_r = min(1, max(0, 1 - (FN + FP + IDSW - (1 - r) n_gt) / (r n_gt)));
  sAMOTA, AMOTA and AMOTP are the sums of sMOTA_r, MOTA_r and MOTP_r divided by 40, so recall
  points a tracker never reaches count as 0.
* MOTA/MOTP/IDSW/Frag/FP/FN "@best" are taken at the threshold with the best MOTA.

Deviation (named here): matching, IDSW and Frag follow TrackEval's CLEAR (``clear.py``), not the
KITTI devkit's Munkres port that AB3DMOT ships; the devkit counts ID switches and fragmentations
slightly differently, so IDS/FRAG (and through them MOTA) can differ by a few counts.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from tracking.evaluation.clear import ClearCounts, clear_counts, clear_matches
from tracking.evaluation.kitti import ClassSequence, KittiRules, apply_rules
from tracking.geometry.transforms import FloatArray

N_RECALL_POINTS = 40


def with_track_mean_scores(seq: ClassSequence) -> ClassSequence:
    """A copy of ``seq`` whose tracker boxes carry the mean score of their whole track."""
    ids = np.concatenate([f.tracker_ids for f in seq.frames] or [np.zeros(0, np.int64)])
    scores = np.concatenate([f.tracker_scores for f in seq.frames] or [np.zeros(0)])
    scores = np.where(np.isfinite(scores), scores, -1.0)  # no score column: AB3DMOT reads -1
    uniq, inverse = np.unique(ids, return_inverse=True)
    sums = np.bincount(inverse, weights=scores, minlength=len(uniq))
    means = (sums / np.maximum(np.bincount(inverse, minlength=len(uniq)), 1))[inverse]
    splits = np.cumsum([len(f.tracker_ids) for f in seq.frames])[:-1]
    frames = [
        replace(f, tracker_scores=m)
        for f, m in zip(seq.frames, np.split(means, splits), strict=True)
    ]
    return ClassSequence(seq.name, frames)


def recall_thresholds(
    tp_scores: FloatArray, n_gt: int, n_points: int = N_RECALL_POINTS
) -> tuple[list[float], list[float]]:
    """Score thresholds (descending) and the nominal recall of each: 1/n, 2/n, ... as reached."""
    scores = np.sort(np.asarray(tp_scores, dtype=np.float64))[::-1]
    thresholds, recalls = [], []
    target = 0.0
    last = len(scores) - 1
    for i, s in enumerate(scores):
        here = (i + 1) / n_gt
        nxt = (i + 2) / n_gt if i < last else here
        # move on while the next box gets closer to the target recall than this one
        if i < last and (nxt - target) < (target - here):
            continue
        thresholds.append(float(s))
        recalls.append(target)
        target += 1.0 / n_points
    return thresholds[1:], recalls[1:]  # the first point is recall 0


def _counts_at(
    seqs: Sequence[ClassSequence], rules: KittiRules, threshold: float, iou: float
) -> ClearCounts:
    """CLEAR counts with the tracks whose mean score is below ``threshold`` removed."""
    total = ClearCounts()
    for seq in seqs:
        keep = [f.tracker_scores >= threshold for f in seq.frames]
        total = total + clear_counts(apply_rules(seq, rules, keep), iou)
    return total


def _tp_scores(
    seqs: Sequence[ClassSequence], rules: KittiRules, iou: float
) -> tuple[FloatArray, int]:
    """Track-mean scores of every true positive with nothing removed, and the gt box count."""
    scores = [np.zeros(0)]
    n_gt = 0
    for seq in seqs:
        scored = apply_rules(seq, rules)
        n_gt += scored.n_gt_dets
        assert scored.tracker_scores is not None
        for m in clear_matches(scored, iou):
            scores.append(scored.tracker_scores[m.t][m.cols])
    return np.concatenate(scores), n_gt


def ab3dmot_metrics(
    seqs: Sequence[ClassSequence], rules: KittiRules, iou: float = 0.25
) -> dict[str, float]:
    """sAMOTA, AMOTA, AMOTP (percent) and the CLEAR numbers at the best-MOTA threshold."""
    seqs = [with_track_mean_scores(s) for s in seqs]
    tp_scores, n_gt = _tp_scores(seqs, rules, iou)
    out = {"sAMOTA": 0.0, "AMOTA": 0.0, "AMOTP": 0.0}
    if n_gt == 0 or len(tp_scores) == 0:
        return out
    thresholds, recalls = recall_thresholds(tp_scores, n_gt)
    best_mota, best_thr = 0.0, -np.inf
    s_sum = m_sum = p_sum = 0.0
    for thr, r in zip(thresholds, recalls, strict=True):
        c = _counts_at(seqs, rules, thr, iou)
        gt_here = c.tp + c.fn
        errors = c.fn + c.fp + c.idsw
        mota = 1.0 - errors / gt_here
        s_sum += min(1.0, max(0.0, 1.0 - (errors - (1.0 - r) * gt_here) / (r * gt_here)))
        m_sum += mota
        p_sum += c.motp_sum / c.tp if c.tp else 0.0
        if mota > best_mota:
            best_mota, best_thr = mota, thr
    best = _counts_at(seqs, rules, best_thr, iou)
    n = float(N_RECALL_POINTS)
    out.update(
        {
            "sAMOTA": 100.0 * s_sum / n,
            "AMOTA": 100.0 * m_sum / n,
            "AMOTP": 100.0 * p_sum / n,
            "best_threshold": float(best_thr),
            "MOTA@best": 100.0 * (best.tp - best.fp - best.idsw) / max(1, best.tp + best.fn),
            "MOTP@best": 100.0 * best.motp_sum / max(1, best.tp),
            "IDSW@best": best.idsw,
            "Frag@best": best.frag,
            "CLR_FP@best": best.fp,
            "CLR_FN@best": best.fn,
        }
    )
    return out
