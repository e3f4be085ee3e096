"""One association round as a value: gate -> clusters -> pair cost -> JPDA marginals.

``associate(prediction, measured, cost, params)`` returns an ``Association``: the gate, its
clusters, the gated (track, detection) pairs with their innovations, and the JPDA marginals
(beta per pair and as a (U, M) matrix, beta0 per track). The updater (``kalman.pda_update``) and
the lifecycle's hit rule consume it; every round of both trackers builds one the same way. The
pieces stay pure functions in ``gating``, ``costs`` and ``jpda``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import numpy as np

from tracking.config import AssociationConfig
from tracking.gating import candidate_pairs, chi2_gate, mahalanobis_sq
from tracking.geometry.transforms import FloatArray
from tracking.jpda import (
    Clusters,
    gate_clusters,
    hungarian_matches,
    jpda_marginals,
    mbest_cluster,
    row_entropy,
)

PairCost = Callable[[np.ndarray, np.ndarray], FloatArray]
"""(track index (E,), detection index (E,)) -> (E,) cost of each gated pair (already / T)."""

Marginals = Callable[[FloatArray], tuple[FloatArray, FloatArray]]
"""(E,) pair costs -> JPDA (beta (U, M), beta0 (U,)) of the round's gate and clusters."""


@dataclass(frozen=True)
class AssociationParams:
    """The numbers of one association round, derived once from ``AssociationConfig``."""

    gate_probability: float
    miss_cost: float  # -log(1 - P_D): a track without a detection
    pair_cost: float  # -log(P_D / lambda): added to every pair's cost
    mahalanobis_weight: float  # adds 0.5 * w * Mahalanobis^2 to the pair cost
    m_best: int
    method: str
    exact_max_tracks: int
    exact_max_events: int
    huge_cluster_tracks: int
    huge_cluster_m_best: int

    @staticmethod
    def from_config(ac: AssociationConfig, *, mahalanobis_weight: bool = True) -> AssociationParams:
        """``mahalanobis_weight=False``: the round ignores ``ac.mahalanobis_weight`` (the
        3D tracker's 2D-only round, as before this option existed)."""
        return AssociationParams(
            gate_probability=ac.gate_probability,
            miss_cost=float(-np.log(1.0 - ac.detection_prob)),
            pair_cost=float(-np.log(ac.detection_prob / ac.clutter_density)),
            mahalanobis_weight=ac.mahalanobis_weight if mahalanobis_weight else 0.0,
            m_best=ac.m_best,
            method=ac.method,
            exact_max_tracks=ac.exact_max_tracks,
            exact_max_events=ac.exact_max_events,
            huge_cluster_tracks=ac.huge_cluster_tracks,
            huge_cluster_m_best=ac.huge_cluster_m_best,
        )

    def gate_threshold(self, dof: int) -> float:
        return _gate_threshold(self.gate_probability, dof)


@cache
def _gate_threshold(probability: float, dof: int) -> float:
    return chi2_gate(probability, dof)


@dataclass(frozen=True)
class MeasurementPrediction:
    """U predicted tracks seen in one measurement space of Dz dimensions.

    mean: (U, Dz) predicted measurement h(x); s_inv: (U, Dz, Dz) inverse innovation covariance
    (H P H^T + R)^-1; residual(measured (E, Dz), mean (E, Dz)) -> (E, Dz) innovations (angle or
    seam aware). s_trace: (U,) trace of S to pre-select pairs by distance on the first
    ``prefilter_dims`` coordinates (a necessary condition of the gate, ``candidate_pairs``);
    None tests every pair.
    """

    mean: FloatArray
    s_inv: FloatArray
    residual: Callable[[FloatArray, FloatArray], FloatArray]
    s_trace: FloatArray | None = None
    prefilter_dims: int = 3


@dataclass(frozen=True)
class CostChoice:
    """Which pair cost feeds the JPDA.

    iou: the IoU cost; appearance: the feature-distance cost (NaN where a track has no feature
    yet), or None: the IoU cost everywhere. rule 'entropy': per cluster the cost whose marginals
    have the lower entropy (the paper's rule); 'appearance': the appearance cost; 'sum': both
    costs added, i.e. the two negative log-likelihoods of one joint likelihood that treats the
    overlap and the feature distance as independent cues (not in the paper). Either way a
    cluster holding a pair without an appearance cost uses the IoU cost.
    """

    iou: PairCost
    appearance: PairCost | None = None
    rule: str = "entropy"

    def marginals(
        self, track: np.ndarray, det: np.ndarray, clusters: Clusters, marginals: Marginals
    ) -> tuple[FloatArray, FloatArray]:
        if self.appearance is None:
            return marginals(self.iou(track, det))
        app = self.appearance(track, det)
        finite = np.isfinite(app)
        bad_cl = np.unique(clusters.track_label[track[~finite]])  # clusters lacking a feature
        if self.rule == "sum":
            keep = ~np.isin(clusters.track_label[track], bad_cl)
            iou = self.iou(track, det)
            return marginals(np.where(keep, iou + np.where(finite, app, 0.0), iou))
        beta_a, beta0_a = marginals(np.where(finite, app, 0.0))
        if self.rule == "appearance" and not len(bad_cl):
            return beta_a, beta0_a  # no cluster needs the IoU marginals
        beta, beta0 = marginals(self.iou(track, det))
        if self.rule == "appearance":
            use_a = np.ones(clusters.n, dtype=bool)
        else:
            h_a = np.bincount(clusters.track_label, row_entropy(beta_a, beta0_a), clusters.n)
            h_i = np.bincount(clusters.track_label, row_entropy(beta, beta0), clusters.n)
            use_a = h_a < h_i
        use_a[bad_cl] = False
        rows = use_a[clusters.track_label]
        beta[rows], beta0[rows] = beta_a[rows], beta0_a[rows]
        return beta, beta0


def distinct_rows(track: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Distinct sorted values of ``track`` (E,) in [0, n) and each entry's index into them
    (``np.unique(track, return_inverse=True)``, faster)."""
    present = np.bincount(track, minlength=n) > 0
    rows = np.flatnonzero(present)
    lookup = np.cumsum(present) - 1
    return rows, lookup[track]


@dataclass(frozen=True)
class Association:
    """One round's association of U tracks with M detections (E gated pairs).

    gate: (U, M) bool; clusters: its connected components; track, det: (E,) int64 the pairs,
    row-major; innovation: (E, Dz) measured minus predicted; s_inv: (U, Dz, Dz) from the
    prediction; beta: (U, M) JPDA marginals (0 outside the gate); beta0: (U,) miss probability;
    pair_beta: (E,) beta of each pair; rows: the tracks with a pair (sorted); local: (E,) each
    pair's index into ``rows`` (what ``kalman.pda_update`` takes as ``pair_track``);
    huge_clusters: clusters whose marginals came from only ``huge_cluster_m_best`` joint events.
    """

    gate: np.ndarray
    clusters: Clusters
    track: np.ndarray
    det: np.ndarray
    innovation: FloatArray
    s_inv: FloatArray
    beta: FloatArray
    beta0: FloatArray
    pair_beta: FloatArray
    rows: np.ndarray
    local: np.ndarray
    huge_clusters: int = 0

    @property
    def n_pairs(self) -> int:
        return len(self.track)

    def matches(self, p_assn: float) -> tuple[np.ndarray, np.ndarray]:
        """(track, detection) index pairs of the Hungarian match on beta with beta >= p_assn."""
        return hungarian_matches(self.beta, p_assn, self.clusters)


def gated_pairs(
    prediction: MeasurementPrediction, measured: FloatArray, threshold: float
) -> tuple[np.ndarray, np.ndarray, FloatArray, FloatArray]:
    """(track, det, innovation, squared Mahalanobis distance) of the pairs inside the gate."""
    U, M = len(prediction.mean), len(measured)
    if prediction.s_trace is not None:
        k = prediction.prefilter_dims
        ti, dj = candidate_pairs(
            prediction.mean[:, :k], measured[:, :k], prediction.s_trace, threshold
        )
    else:
        ti, dj = np.divmod(np.arange(U * M), M)
    nu = prediction.residual(measured[dj], prediction.mean[ti])
    maha = mahalanobis_sq(nu, prediction.s_inv, ti)
    ok = maha <= threshold
    return ti[ok], dj[ok], nu[ok], maha[ok]


def split_huge(
    clusters: Clusters, limit: int
) -> tuple[Clusters, list[tuple[np.ndarray, np.ndarray]]]:
    """(the clusters without those of more than ``limit`` tracks, the (tracks, detections) of
    those). The first is what ``jpda_marginals`` runs on; a huge cluster's tracks read as single
    there (their closed-form marginals are overwritten by the caller)."""
    members = clusters.members()
    big = [i for i, (ti, _) in enumerate(members) if len(ti) > limit]
    if not big:
        return clusters, []
    small = np.ones(len(members), dtype=bool)
    small[big] = False
    rest = Clusters(
        clusters.track_label,
        clusters.det_label,
        clusters.multi[small],
        clusters.n,
        [m for m, s in zip(members, small, strict=True) if s],
    )
    return rest, [members[i] for i in big]


def _marginals_bounded(
    costs: FloatArray,
    gate: np.ndarray,
    miss_cost: FloatArray,
    clusters: Clusters,
    p: AssociationParams,
) -> tuple[FloatArray, FloatArray, int]:
    """``jpda_marginals`` with clusters of more than ``p.huge_cluster_tracks`` tracks given only
    their ``p.huge_cluster_m_best`` best joint events; (beta, beta0, number of huge clusters)."""
    rest, huge = split_huge(clusters, p.huge_cluster_tracks)
    beta, beta0 = jpda_marginals(
        costs,
        gate,
        miss_cost,
        p.m_best,
        method=p.method,
        exact_max_tracks=p.exact_max_tracks,
        exact_max_events=p.exact_max_events,
        clusters=rest,
    )
    for ti, dj in huge:
        sub = np.ix_(ti, dj)
        b, b0 = mbest_cluster(costs[sub], gate[sub], miss_cost[ti], p.huge_cluster_m_best)
        beta[ti] = 0.0
        beta[sub] = b
        beta0[ti] = b0
    return beta, beta0, len(huge)


def associate(
    prediction: MeasurementPrediction,
    measured: FloatArray,
    cost: CostChoice,
    params: AssociationParams,
) -> Association:
    """Gate U predicted tracks against M measurements (M, Dz), cluster, cost, JPDA.

    With no gated pair the marginals are beta = 0, beta0 = 1 (no JPDA is run).
    """
    U, M = len(prediction.mean), len(measured)
    threshold = params.gate_threshold(prediction.mean.shape[1])
    ti, dj, nu, maha = gated_pairs(prediction, measured, threshold)
    gate = np.zeros((U, M), dtype=bool)
    gate[ti, dj] = True
    clusters = gate_clusters(gate)
    n_huge = 0
    if not len(ti):
        beta, beta0 = np.zeros((U, M)), np.ones(U)
    else:
        if params.mahalanobis_weight:
            extra: FloatArray | float = params.pair_cost + 0.5 * params.mahalanobis_weight * maha
        else:
            extra = params.pair_cost

        def marginals(pair_cost: FloatArray) -> tuple[FloatArray, FloatArray]:
            nonlocal n_huge
            costs = np.zeros((U, M))
            costs[ti, dj] = pair_cost + extra
            beta, beta0, n_huge = _marginals_bounded(
                costs, gate, np.full(U, params.miss_cost), clusters, params
            )
            return beta, beta0

        beta, beta0 = cost.marginals(ti, dj, clusters, marginals)
    rows, local = distinct_rows(ti, U)
    return Association(
        gate=gate,
        clusters=clusters,
        track=ti,
        det=dj,
        innovation=nu,
        s_inv=prediction.s_inv,
        beta=beta,
        beta0=beta0,
        pair_beta=beta[ti, dj],
        rows=rows,
        local=local,
        huge_clusters=n_huge,
    )
