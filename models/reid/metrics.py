"""Retrieval metrics: rank-1 (CMC top-1) and mean average precision, numpy only."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class RetrievalResult:
    """rank1, mAP in [0, 1]; num_queries: queries with at least one true match in their gallery;
    ranking: (Q, G) gallery indices by increasing distance, excluded items last."""

    rank1: float
    mAP: float
    num_queries: int
    ranking: NDArray[np.int64]


def retrieval_metrics(
    distances: NDArray[np.floating],
    query_ids: NDArray,
    gallery_ids: NDArray,
    excluded: NDArray[np.bool_] | None = None,
) -> RetrievalResult:
    """distances: (Q, G); *_ids: identity keys; excluded: (Q, G) True where a gallery item must
    not count for that query (itself, the same frame). Queries without a match are skipped."""
    distances = np.asarray(distances, dtype=np.float64)
    q, g = distances.shape
    query_ids, gallery_ids = np.asarray(query_ids), np.asarray(gallery_ids)
    if query_ids.shape != (q,) or gallery_ids.shape != (g,):
        raise ValueError(
            f"ids of shapes {query_ids.shape}, {gallery_ids.shape} for distances {distances.shape}"
        )
    excluded = np.zeros((q, g), dtype=bool) if excluded is None else np.asarray(excluded, bool)
    masked = np.where(excluded, np.inf, distances)
    ranking = np.argsort(masked, axis=1, kind="stable")
    matches = (query_ids[:, None] == gallery_ids[None, :]) & ~excluded
    ranked_matches = np.take_along_axis(matches, ranking, axis=1)
    valid = ranked_matches.any(1)
    if not valid.any():
        return RetrievalResult(0.0, 0.0, 0, ranking)
    hits = ranked_matches[valid]
    rank1 = float(hits[:, 0].mean())
    cumulative = np.cumsum(hits, axis=1)
    positions = np.arange(1, g + 1)[None, :]
    precision_at_hits = np.where(hits, cumulative / positions, 0.0)
    average_precision = precision_at_hits.sum(1) / hits.sum(1)
    return RetrievalResult(rank1, float(average_precision.mean()), int(valid.sum()), ranking)
