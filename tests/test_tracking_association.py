"""tracking.association: the round's value, cross-checked against the obvious slow computation;
the track table's generic field handling; the box models' image conventions."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from tracking.association import (
    AssociationParams,
    CostChoice,
    MeasurementPrediction,
    associate,
    distinct_rows,
)
from tracking.box_models import CylindricalBoxModel, PinholeBoxModel, ScaledHullModel
from tracking.config import AssociationConfig
from tracking.geometry.boxes import KITTI_CAM_TO_GROUND
from tracking.geometry.projection import CylindricalCamera, PinholeCamera
from tracking.geometry.transforms import RigidTransform
from tracking.jpda import exact_cluster, gate_clusters
from tracking.lifecycle import TrackTable, column, optional_column


def scene(seed: int, U: int = 5, M: int = 6):
    rng = np.random.default_rng(seed)
    mean = rng.uniform(0, 6, (U, 2))
    z = np.concatenate(
        [mean[: M // 2] + rng.normal(0, 0.5, (M // 2, 2)), rng.uniform(0, 6, (M - M // 2, 2))]
    )
    S = np.eye(2)[None] * rng.uniform(0.5, 2.0, (U, 1, 1))
    return mean, z, np.linalg.inv(S), np.trace(S, axis1=1, axis2=2)


def dist_cost(mean, z):
    def cost(ti, dj):
        return np.linalg.norm(mean[ti] - z[dj], axis=1)

    return cost


@pytest.mark.parametrize("seed", range(6))
def test_association_equals_the_slow_obvious_computation(seed):
    mean, z, s_inv, s_trace = scene(seed)
    params = AssociationParams.from_config(AssociationConfig(method="exact"))
    pred = MeasurementPrediction(mean, s_inv, lambda a, b: a - b, s_trace, prefilter_dims=2)
    a = associate(pred, z, CostChoice(dist_cost(mean, z)), params)
    # gate: every pair's Mahalanobis distance by loops, no prefilter
    thr = params.gate_threshold(2)
    U, M = len(mean), len(z)
    gate = np.array(
        [
            [(z[j] - mean[t]) @ s_inv[t] @ (z[j] - mean[t]) <= thr for j in range(M)]
            for t in range(U)
        ]
    )
    np.testing.assert_array_equal(a.gate, gate)
    np.testing.assert_array_equal(np.stack([a.track, a.det], 1).reshape(-1, 2), np.argwhere(gate))
    np.testing.assert_allclose(a.innovation, z[a.det] - mean[a.track])
    if not a.n_pairs:
        return
    # marginals: the whole problem as one cluster, enumerated
    cost = np.zeros((U, M))
    cost[a.track, a.det] = np.linalg.norm(mean[a.track] - z[a.det], axis=1) + params.pair_cost
    b, b0 = exact_cluster(cost, gate, np.full(U, params.miss_cost))
    np.testing.assert_allclose(a.beta, b, atol=1e-12)
    np.testing.assert_allclose(a.beta0, b0, atol=1e-12)
    np.testing.assert_array_equal(a.pair_beta, a.beta[a.track, a.det])
    np.testing.assert_array_equal(a.rows[a.local], a.track)
    np.testing.assert_array_equal(a.rows, np.unique(a.track))


def test_no_gated_pair_gives_misses():
    mean = np.zeros((2, 2))
    pred = MeasurementPrediction(mean, np.eye(2)[None].repeat(2, 0), lambda a, b: a - b)
    a = associate(
        pred,
        np.full((3, 2), 100.0),
        CostChoice(dist_cost(mean, mean)),
        AssociationParams.from_config(AssociationConfig()),
    )
    assert a.n_pairs == 0 and not a.gate.any()
    np.testing.assert_array_equal(a.beta0, [1.0, 1.0])
    assert a.matches(0.5)[0].size == 0


def test_appearance_cost_falls_back_to_iou_where_a_track_has_no_feature():
    """Two separate clusters; track 1 has no feature: its cluster takes the IoU marginals."""
    gate = np.array([[True, False], [False, True]])
    clusters = gate_clusters(gate)
    ti, dj = np.nonzero(gate)
    seen = []

    def marginals(c):
        seen.append(c.copy())
        beta = np.zeros((2, 2))
        beta[ti, dj] = c
        return beta, 1.0 - beta.sum(1)

    choice = CostChoice(
        lambda t, d: np.full(len(t), 0.25), lambda t, d: np.array([0.5, np.nan]), "appearance"
    )
    beta, beta0 = choice.marginals(ti, dj, clusters, marginals)
    np.testing.assert_array_equal(np.diag(beta), [0.5, 0.25])
    assert len(seen) == 2
    seen.clear()
    full = CostChoice(
        lambda t, d: np.full(len(t), 0.25), lambda t, d: np.array([0.5, 0.7]), "appearance"
    )
    beta, _ = full.marginals(ti, dj, clusters, marginals)
    np.testing.assert_array_equal(np.diag(beta), [0.5, 0.7])
    assert len(seen) == 1  # no IoU marginals needed


def test_distinct_rows_is_unique_with_inverse():
    t = np.array([4, 1, 1, 7, 4, 0])
    rows, local = distinct_rows(t, 9)
    u, inv = np.unique(t, return_inverse=True)
    np.testing.assert_array_equal(rows, u)
    np.testing.assert_array_equal(local, inv)


@dataclass
class _Table(TrackTable):
    x: np.ndarray = column(3)
    ids: np.ndarray = column(dtype=np.int64)
    feat: np.ndarray | None = optional_column()


def test_track_table_handles_every_declared_field():
    e = _Table.empty()
    assert e.x.shape == (0, 3) and e.ids.dtype == np.int64 and e.feat is None and len(e) == 0
    a = _Table(x=np.ones((2, 3)), ids=np.array([1, 2]), feat=None)
    b = _Table(x=np.zeros((1, 3)), ids=np.array([3]), feat=np.array([[5.0, 6.0]]))
    c = e.append(a).append(b)
    assert len(c) == 3 and c.ids.tolist() == [1, 2, 3]
    np.testing.assert_array_equal(c.feat, [[np.nan, np.nan], [np.nan, np.nan], [5.0, 6.0]])
    s = c.select(np.array([False, True, True]))
    assert s.ids.tolist() == [2, 3] and s.feat.shape == (2, 2)
    assert a.ensure("feat", 4).shape == (2, 4) and np.isnan(a.feat).all()


def test_box_models_report_hulls_in_their_image_convention():
    P2 = np.array([[721.5, 0.0, 609.6, 44.9], [0.0, 721.5, 172.9, 0.2], [0, 0, 1, 0.003]])
    pin = PinholeBoxModel(
        PinholeCamera(P2, 1242, 375, RigidTransform(KITTI_CAM_TO_GROUND.T, np.zeros(3)))
    )
    hull = np.array([[-20.0, 10.0, 1300.0, 400.0]])
    np.testing.assert_array_equal(pin.to_image(hull.copy()), [[0.0, 10.0, 1241.0, 374.0]])
    np.testing.assert_array_equal(pin.canonical(hull.copy()), hull)
    pano = CylindricalBoxModel(
        CylindricalCamera(1128, 144, 144.877, 62.815, RigidTransform.identity())
    )
    seam = np.array([[1100.0, 5.0, 1150.0, 160.0]])  # across the seam: x2 > width stays
    np.testing.assert_array_equal(pano.to_image(seam.copy()), seam)
    np.testing.assert_array_equal(pano.canonical(seam + [1128.0, 0, 1128.0, 0]), seam)
    for inner in (pin, pano):
        scaled = ScaledHullModel(inner, 0.5, 0.5)
        np.testing.assert_array_equal(scaled.to_image(hull.copy()), inner.to_image(hull.copy()))
        np.testing.assert_array_equal(
            scaled.canonical(seam + [1128.0, 0, 1128.0, 0]),
            inner.canonical(seam + [1128.0, 0, 1128.0, 0]),
        )


def test_sum_rule_adds_the_costs_and_falls_back_to_iou_per_cluster():
    """Rule 'sum': the marginals see IoU + appearance per pair; a cluster holding a track
    without a feature sees its IoU cost alone, the other cluster is unaffected."""
    gate = np.array([[True, True, False], [True, True, False], [False, False, True]])
    clusters = gate_clusters(gate)  # tracks {0, 1} and {2}
    ti, dj = np.nonzero(gate)
    iou_c = np.array([0.1, 0.2, 0.3, 0.4, 0.5])
    seen = []

    def marginals(c):
        seen.append(c.copy())
        beta = np.zeros((3, 3))
        beta[ti, dj] = c
        return beta, np.zeros(3)

    both = CostChoice(lambda t, d: iou_c, lambda t, d: np.array([1.0, 2.0, 3.0, 4.0, 5.0]), "sum")
    both.marginals(ti, dj, clusters, marginals)
    np.testing.assert_allclose(seen[-1], [1.1, 2.2, 3.3, 4.4, 5.5])
    nan_in_2 = CostChoice(
        lambda t, d: iou_c, lambda t, d: np.array([1.0, 2.0, 3.0, 4.0, np.nan]), "sum"
    )
    nan_in_2.marginals(ti, dj, clusters, marginals)
    np.testing.assert_allclose(seen[-1], [1.1, 2.2, 3.3, 4.4, 0.5])
    nan_in_01 = CostChoice(
        lambda t, d: iou_c, lambda t, d: np.array([np.nan, 2.0, 3.0, 4.0, 5.0]), "sum"
    )
    nan_in_01.marginals(ti, dj, clusters, marginals)
    np.testing.assert_allclose(seen[-1], [0.1, 0.2, 0.3, 0.4, 5.5])
    assert len(seen) == 3  # one marginal computation per call
