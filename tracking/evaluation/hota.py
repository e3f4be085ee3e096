"""HOTA (Luiten et al., IJCV 2021): detection, association and localisation accuracy at the 19
localisation thresholds alpha = 0.05, 0.10, ..., 0.95, averaged over alpha.

Per frame, boxes are matched by a Hungarian assignment that maximises similarity weighted by the
global alignment score of the two tracks (how much of their lives they overlap, over the whole
sequence), then pairs below alpha are dropped. AssA is the mean, over true positives, of the
track-pair Jaccard |TPA| / (|TPA| + |FNA| + |FPA|).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from tracking.evaluation.clear import EPS
from tracking.evaluation.sequence import SequenceData
from tracking.geometry.transforms import FloatArray

ALPHAS = np.arange(1, 20) * 0.05


def _zeros() -> FloatArray:
    return np.zeros(len(ALPHAS))


@dataclass
class HotaCounts:
    """Summable HOTA counts, one entry per alpha. ``ass_*_sum`` are sums over true positives."""

    tp: FloatArray = field(default_factory=_zeros)
    fn: FloatArray = field(default_factory=_zeros)
    fp: FloatArray = field(default_factory=_zeros)
    ass_a_sum: FloatArray = field(default_factory=_zeros)
    ass_re_sum: FloatArray = field(default_factory=_zeros)
    ass_pr_sum: FloatArray = field(default_factory=_zeros)
    loc_sum: FloatArray = field(default_factory=_zeros)

    def __add__(self, other: HotaCounts) -> HotaCounts:
        return HotaCounts(
            *(getattr(self, k) + getattr(other, k) for k in self.__dataclass_fields__)
        )


def _alignment_scores(seq: SequenceData) -> FloatArray:
    """(n_gt_ids, n_tracker_ids) global alignment score of every track pair."""
    potential = np.zeros((seq.n_gt_ids, seq.n_tracker_ids))
    gt_count = np.zeros((seq.n_gt_ids, 1))
    trk_count = np.zeros((1, seq.n_tracker_ids))
    for t in range(seq.n_frames):
        g, k, sim = seq.gt_index[t], seq.tracker_index[t], seq.similarity[t]
        denom = sim.sum(0)[None, :] + sim.sum(1)[:, None] - sim
        share = np.zeros_like(sim)
        ok = denom > EPS
        share[ok] = sim[ok] / denom[ok]
        potential[g[:, None], k[None, :]] += share
        gt_count[g] += 1
        trk_count[0, k] += 1
    return potential / (gt_count + trk_count - potential)


def hota_counts(seq: SequenceData) -> HotaCounts:
    """HOTA counts of a validated sequence."""
    out = HotaCounts()
    n_gt, n_trk = seq.n_gt_dets, seq.n_tracker_dets
    if n_trk == 0 or n_gt == 0:
        out.fn += n_gt
        out.fp += n_trk
        return out
    align = _alignment_scores(seq)
    matches = np.zeros((len(ALPHAS), seq.n_gt_ids, seq.n_tracker_ids))
    gt_count = np.zeros((seq.n_gt_ids, 1))
    trk_count = np.zeros((1, seq.n_tracker_ids))
    for t in range(seq.n_frames):
        g, k, sim = seq.gt_index[t], seq.tracker_index[t], seq.similarity[t]
        gt_count[g] += 1
        trk_count[0, k] += 1
        if len(g) == 0 or len(k) == 0:
            out.fn += len(g)
            out.fp += len(k)
            continue
        rows, cols = linear_sum_assignment(-(align[g[:, None], k[None, :]] * sim))
        pair_sim = sim[rows, cols]
        passed = pair_sim[None, :] >= ALPHAS[:, None] - EPS  # (A, M)
        n_match = passed.sum(axis=1)
        out.tp += n_match
        out.fn += len(g) - n_match
        out.fp += len(k) - n_match
        out.loc_sum += (passed * pair_sim[None, :]).sum(axis=1)
        a_idx, m_idx = np.nonzero(passed)
        np.add.at(matches, (a_idx, g[rows[m_idx]], k[cols[m_idx]]), 1)
    union = gt_count[None] + trk_count[None] - matches
    out.ass_a_sum = (matches * matches / np.maximum(1, union)).sum(axis=(1, 2))
    out.ass_re_sum = (matches * matches / np.maximum(1, gt_count[None])).sum(axis=(1, 2))
    out.ass_pr_sum = (matches * matches / np.maximum(1, trk_count[None])).sum(axis=(1, 2))
    return out


def hota_curves(c: HotaCounts) -> dict[str, FloatArray]:
    """Every HOTA sub-metric as a (19,) curve over ``ALPHAS``."""
    tp = np.maximum(1, c.tp)
    det_re = c.tp / np.maximum(1, c.tp + c.fn)
    det_pr = c.tp / np.maximum(1, c.tp + c.fp)
    det_a = c.tp / np.maximum(1, c.tp + c.fn + c.fp)
    ass_a = c.ass_a_sum / tp
    return {
        "HOTA": np.sqrt(det_a * ass_a),
        "DetA": det_a,
        "AssA": ass_a,
        "DetRe": det_re,
        "DetPr": det_pr,
        "AssRe": c.ass_re_sum / tp,
        "AssPr": c.ass_pr_sum / tp,
        # an alpha without true positives has perfect localisation by convention (as TrackEval)
        "LocA": np.maximum(1e-10, c.loc_sum) / np.maximum(1e-10, c.tp),
        "OWTA": np.sqrt(det_re * ass_a),
    }


def hota_metrics(c: HotaCounts) -> dict[str, float]:
    """HOTA, DetA, AssA, LocA, DetRe, DetPr, AssRe, AssPr, OWTA (means over alpha), HOTA(0), LocA(0)."""
    curves = hota_curves(c)
    out = {name: float(curve.mean()) for name, curve in curves.items()}
    out["HOTA(0)"] = float(curves["HOTA"][0])
    out["LocA(0)"] = float(curves["LocA"][0])
    out["HOTALocA(0)"] = out["HOTA(0)"] * out["LocA(0)"]
    out["HOTA_TP"] = float(c.tp.sum())  # summed over alphas, for reference
    return out
