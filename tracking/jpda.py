"""JPDA marginal association probabilities, cluster by cluster.

A joint event assigns each track of a cluster either one of its gated detections or a miss, with
no detection used twice. Its weight is ``exp(-(sum of pair costs + sum of miss costs))``; pair
costs are negative log-likelihood ratios against clutter, so unassigned detections add nothing.
The marginals are beta[t, j] = P(track t <- detection j) and beta0[t] = P(track t missed).

Clusters are the connected components of the track-detection gate graph. Single-track clusters
have a closed form (vectorised over all of them); small clusters are enumerated exactly; large
ones are approximated by the m best joint events (Murty's k-best assignments).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from tracking.geometry.transforms import FloatArray
from tracking.murty import k_best_assignments

SMALL_GRAPH = 48  # tracks; below this the dense closure beats building a sparse graph


@dataclass
class Clusters:
    """Connected components of the gate graph.

    track_label: (T,) int64 cluster of each track; det_label: (M,) int64, -1 for detections in
    no gate; multi: ids of clusters with two or more tracks; n: number of clusters with a track.
    """

    track_label: np.ndarray
    det_label: np.ndarray
    multi: np.ndarray
    n: int
    _members: list[tuple[np.ndarray, np.ndarray]] | None = None

    def members(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """(track indices, detection indices) of each multi-track cluster, in ``multi`` order."""
        if self._members is None:
            is_multi = np.zeros(self.n + 1, dtype=bool)
            is_multi[self.multi] = True
            out = []
            if len(self.multi):
                t_idx = np.flatnonzero(is_multi[self.track_label])
                d_idx = np.flatnonzero(is_multi[self.det_label])
                t_sorted = t_idx[np.argsort(self.track_label[t_idx], kind="stable")]
                d_sorted = d_idx[np.argsort(self.det_label[d_idx], kind="stable")]
                t_split = np.searchsorted(self.track_label[t_sorted], self.multi)
                d_split = np.searchsorted(self.det_label[d_sorted], self.multi)
                t_parts = np.split(t_sorted, t_split[1:])
                d_parts = np.split(d_sorted, d_split[1:])
                out = list(zip(t_parts, d_parts, strict=True))
            self._members = out
        return self._members

    def single_track(self) -> np.ndarray:
        """(T,) bool: the track is alone in its cluster."""
        if not len(self.multi):
            return np.ones(len(self.track_label), dtype=bool)
        is_multi = np.zeros(self.n, dtype=bool)
        is_multi[self.multi] = True
        return ~is_multi[self.track_label]


def gate_clusters(gate: np.ndarray) -> Clusters:
    """Clusters of a (T, M) bool gate matrix."""
    T, M = gate.shape
    col_count = gate.sum(axis=0)
    if M == 0 or col_count.max(initial=0) <= 1:
        # no detection shared: every track is its own cluster (the common case; skips csgraph)
        det_label = np.where(col_count > 0, gate.argmax(axis=0), -1)
        return Clusters(np.arange(T), det_label, np.zeros(0, dtype=np.int64), T)
    if T <= SMALL_GRAPH:
        track_label = _track_components_dense(gate)
        n = int(track_label.max()) + 1
        # a gated detection belongs to the cluster of any track gating it
        det_label = np.where(col_count > 0, track_label[gate.argmax(axis=0)], -1)
    else:
        ti, dj = np.nonzero(gate)
        g = coo_matrix((np.ones(len(ti)), (ti, T + dj)), shape=(T + M, T + M))
        _, labels = connected_components(g, directed=False)
        # renumber so that track clusters come first as 0..n-1
        uniq, track_label = np.unique(labels[:T], return_inverse=True)
        lookup = np.full(labels.max() + 1, -1, dtype=np.int64)
        lookup[uniq] = np.arange(len(uniq))
        det_label = np.where(col_count > 0, lookup[labels[T:]], -1)
        n = len(uniq)
    counts = np.bincount(track_label, minlength=n)
    return Clusters(track_label, det_label, np.nonzero(counts > 1)[0], n)


def _track_components_dense(gate: np.ndarray) -> np.ndarray:
    """(T,) component labels 0..n-1 of the tracks, by transitive closure of the track graph.

    Two tracks are adjacent when they gate a common detection; squaring the reachability
    matrix doubles the path length covered, so log2(T) products suffice. Used for small T,
    where it is cheaper than building a sparse graph; equal to ``connected_components``.
    """
    g = gate.astype(np.float64)
    reach = (g @ g.T) > 0
    np.fill_diagonal(reach, True)
    while True:
        r = reach.astype(np.float64)
        nxt = (r @ r) > 0
        if (nxt == reach).all():
            break
        reach = nxt
    first = reach.argmax(axis=1)  # smallest track index in each component
    _, label = np.unique(first, return_inverse=True)
    return label


def enumerate_events(gate: np.ndarray) -> np.ndarray:
    """(E, t) all joint events of a (t, m) gate: column index per track, -1 for a miss."""
    t = gate.shape[0]
    events = np.zeros((1, 0), dtype=np.int64)
    for i in range(t):
        options = np.concatenate([[-1], np.nonzero(gate[i])[0]])
        rep = np.repeat(events, len(options), axis=0)
        col = np.tile(options, len(events))
        ok = (col == -1) | ~(rep == col[:, None]).any(axis=1)
        events = np.concatenate([rep[ok], col[ok, None]], axis=1)
    return events


def _marginals_from_events(
    events: np.ndarray, log_w: FloatArray, m: int
) -> tuple[FloatArray, FloatArray]:
    t = events.shape[1]
    p = np.exp(log_w - log_w.max())
    p /= p.sum()
    idx = (np.arange(t)[None, :] * (m + 1) + events + 1).ravel()
    acc = np.bincount(idx, weights=np.repeat(p, t), minlength=t * (m + 1)).reshape(t, m + 1)
    return acc[:, 1:].astype(np.float64), acc[:, 0].astype(np.float64)


def exact_cluster(
    cost: FloatArray, gate: np.ndarray, miss_cost: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Exact marginals of one cluster by enumerating its joint events: (t, m), (t,)."""
    t, m = cost.shape
    events = enumerate_events(gate)
    rows = np.arange(t)[None, :]
    assigned = events >= 0
    pair = np.where(assigned, cost[rows, np.maximum(events, 0)], 0.0)
    log_w = -(pair.sum(axis=1) + np.where(assigned, 0.0, miss_cost[None, :]).sum(axis=1))
    return _marginals_from_events(events, log_w, m)


def mbest_cluster(
    cost: FloatArray, gate: np.ndarray, miss_cost: FloatArray, m_best: int
) -> tuple[FloatArray, FloatArray]:
    """Marginals of one cluster from its ``m_best`` most likely joint events (Murty)."""
    t, m = cost.shape
    aug = np.full((t, m + t), np.inf)
    aug[:, :m] = np.where(gate, cost, np.inf)
    aug[np.arange(t), m + np.arange(t)] = miss_cost
    costs, assn = k_best_assignments(aug, m_best)
    events = np.where(assn >= m, -1, assn)
    return _marginals_from_events(events, -costs, m)


def event_bound(gate: np.ndarray) -> float:
    """Upper bound on the number of joint events: prod over tracks of (gated detections + 1)."""
    return float(np.prod(gate.sum(axis=1) + 1.0))


def jpda_marginals(
    costs: FloatArray,
    gate: np.ndarray,
    miss_cost: FloatArray,
    m_best: int | None = 50,
    *,
    method: str = "auto",
    exact_max_tracks: int = 6,
    exact_max_events: int = 20000,
    clusters: Clusters | None = None,
) -> tuple[FloatArray, FloatArray]:
    """JPDA marginals for T tracks and M detections.

    costs: (T, M) pair costs (negative log-likelihood ratios; read only where gated);
    gate: (T, M) bool; miss_cost: (T,) cost of a track having no detection.
    method: 'auto' (exact for small clusters, m-best above the caps), 'exact', 'mbest'.
    Returns beta (T, M) and beta0 (T,), each track's row summing with beta0 to 1.
    """
    T, M = gate.shape
    beta = np.zeros((T, M))
    beta0 = np.ones(T)
    if T == 0:
        return beta, beta0
    if clusters is None:
        clusters = gate_clusters(gate)
    single = clusters.single_track()
    if single.any():
        # closed form: P(j) proportional to exp(-c_j), P(miss) to exp(-miss)
        rows = np.nonzero(single)[0]
        g = gate[rows]
        logit = np.where(g, -costs[rows], -np.inf)
        lm = -miss_cost[rows]
        top = np.maximum(logit.max(axis=1, initial=-np.inf), lm)
        e = np.exp(logit - top[:, None])
        e0 = np.exp(lm - top)
        z = e.sum(axis=1) + e0
        beta[rows] = e / z[:, None]
        beta0[rows] = e0 / z
    for ti, dj in clusters.members():
        sub_gate = gate[np.ix_(ti, dj)]
        sub_cost = costs[np.ix_(ti, dj)]
        use_exact = method == "exact" or (
            method == "auto"
            and len(ti) <= exact_max_tracks
            and event_bound(sub_gate) <= exact_max_events
        )
        if use_exact or m_best is None:
            b, b0 = exact_cluster(sub_cost, sub_gate, miss_cost[ti])
        else:
            b, b0 = mbest_cluster(sub_cost, sub_gate, miss_cost[ti], m_best)
        beta[np.ix_(ti, dj)] = b
        beta0[ti] = b0
    return beta, beta0


def row_entropy(beta: FloatArray, beta0: FloatArray) -> FloatArray:
    """(T,) entropy (nats) of each track's association distribution [beta0, beta_1..beta_M]."""

    def h(p: FloatArray) -> FloatArray:
        return -np.where(p > 0, p * np.log(np.where(p > 0, p, 1.0)), 0.0)

    return h(beta).sum(axis=1) + h(beta0)


def hungarian_matches(
    beta: FloatArray, p_assn: float, clusters: Clusters
) -> tuple[np.ndarray, np.ndarray]:
    """Track/detection index pairs of the max-probability assignment with beta >= p_assn.

    The Hungarian assignment on the marginals decomposes over clusters: single-track clusters
    take their arg-max detection; multi-track clusters solve their own small assignment.
    """
    T, M = beta.shape
    if T == 0 or M == 0:
        e = np.zeros(0, dtype=np.int64)
        return e, e
    best = beta.argmax(axis=1)
    take = beta[np.arange(T), best] >= p_assn
    take &= clusters.single_track()
    tr = [np.nonzero(take)[0]]
    de = [best[take]]
    for ti, dj in clusters.members():
        sub = beta[np.ix_(ti, dj)]
        r, k = linear_sum_assignment(sub, maximize=True)
        ok = sub[r, k] >= p_assn
        tr.append(ti[r[ok]])
        de.append(dj[k[ok]])
    return np.concatenate(tr), np.concatenate(de)
