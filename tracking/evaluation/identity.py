"""Identity metrics IDF1 / IDP / IDR (Ristani et al. 2016).

One global one-to-one assignment of ground-truth tracks to tracker tracks per sequence minimising
IDFN + IDFP; a frame's pair counts as an identity true positive when its similarity is at least
the threshold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from tracking.evaluation.sequence import SequenceData

# Cost that forbids an assignment cell (a track paired with another's dummy).
_FORBIDDEN = 1e10


@dataclass
class IdentityCounts:
    idtp: int = 0
    idfn: int = 0
    idfp: int = 0

    def __add__(self, other: IdentityCounts) -> IdentityCounts:
        return IdentityCounts(
            self.idtp + other.idtp, self.idfn + other.idfn, self.idfp + other.idfp
        )


def identity_counts(seq: SequenceData, threshold: float = 0.5) -> IdentityCounts:
    """IDTP / IDFN / IDFP of a validated sequence."""
    n_gt, n_trk = seq.n_gt_dets, seq.n_tracker_dets
    if n_trk == 0 or n_gt == 0:
        return IdentityCounts(0, n_gt, n_trk)
    ng, nk = seq.n_gt_ids, seq.n_tracker_ids
    overlap = np.zeros((ng, nk))
    gt_count = np.zeros(ng)
    trk_count = np.zeros(nk)
    for t in range(seq.n_frames):
        g, k = seq.gt_index[t], seq.tracker_index[t]
        ii, jj = np.nonzero(seq.similarity[t] >= threshold)
        np.add.at(overlap, (g[ii], k[jj]), 1)
        np.add.at(gt_count, g, 1)
        np.add.at(trk_count, k, 1)
    # Rows: gt tracks then one dummy per tracker track; columns: tracker tracks then one dummy
    # per gt track. A gt track left unpaired (its own dummy) costs all its boxes as IDFN.
    fn = np.zeros((ng + nk, nk + ng))
    fp = np.zeros((ng + nk, nk + ng))
    fn[:ng, :nk] = gt_count[:, None] - overlap
    fn[:ng, nk:] = _FORBIDDEN
    fn[np.arange(ng), nk + np.arange(ng)] = gt_count
    fp[:ng, :nk] = trk_count[None, :] - overlap
    fp[ng:, :nk] = _FORBIDDEN
    fp[ng + np.arange(nk), np.arange(nk)] = trk_count
    rows, cols = linear_sum_assignment(fn + fp)
    idfn = int(fn[rows, cols].sum())
    idfp = int(fp[rows, cols].sum())
    return IdentityCounts(int(gt_count.sum()) - idfn, idfn, idfp)


def identity_metrics(c: IdentityCounts) -> dict[str, float]:
    return {
        "IDF1": c.idtp / max(1.0, c.idtp + 0.5 * c.idfp + 0.5 * c.idfn),
        "IDR": c.idtp / max(1.0, c.idtp + c.idfn),
        "IDP": c.idtp / max(1.0, c.idtp + c.idfp),
        "IDTP": c.idtp,
        "IDFN": c.idfn,
        "IDFP": c.idfp,
    }
