"""How well an embedding ranks same-identity detections across frames: rank-1 and mAP.

Every detection is a query; its gallery is every detection of the same sequence in *another*
frame (a detection is never matched within its own frame, where identities are trivially apart).
Queries with no same-identity detection in the gallery are left out and counted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class RetrievalMetrics:
    rank1: float
    mAP: float
    num_queries: int
    num_skipped: int

    def as_dict(self) -> dict:
        return {
            "rank1": self.rank1,
            "mAP": self.mAP,
            "num_queries": self.num_queries,
            "num_skipped": self.num_skipped,
        }


def cross_frame_retrieval(
    features: NDArray, identities: NDArray, frames: NDArray, sequences: NDArray | None = None
) -> RetrievalMetrics:
    """features (N, D) (compared by Euclidean distance), identities/frames/sequences (N,)."""
    f = np.asarray(features, dtype=np.float64)
    ids = np.asarray(identities)
    fr = np.asarray(frames)
    seq = np.zeros(len(f), dtype=np.int64) if sequences is None else np.asarray(sequences)
    if not (len(f) == len(ids) == len(fr) == len(seq)):
        raise ValueError("cross_frame_retrieval: features, identities, frames differ in length")
    sq = (f * f).sum(1)
    dist = sq[:, None] + sq[None, :] - 2.0 * f @ f.T
    rank1, aps, skipped = [], [], 0
    for q in range(len(f)):
        gallery = np.flatnonzero((seq == seq[q]) & (fr != fr[q]))
        match = ids[gallery] == ids[q]
        if not match.any():
            skipped += 1
            continue
        order = np.argsort(dist[q, gallery], kind="stable")
        hits = match[order]
        rank1.append(float(hits[0]))
        pos = np.flatnonzero(hits)
        aps.append(float(np.mean((np.arange(len(pos)) + 1) / (pos + 1))))
    n = len(rank1)
    return RetrievalMetrics(
        rank1=float(np.mean(rank1)) if n else 0.0,
        mAP=float(np.mean(aps)) if n else 0.0,
        num_queries=n,
        num_skipped=skipped,
    )
