"""JPDA marginals and Murty's k-best against brute force on small random problems."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from tracking.jpda import (
    enumerate_events,
    exact_cluster,
    gate_clusters,
    hungarian_matches,
    jpda_marginals,
    mbest_cluster,
)
from tracking.murty import k_best_assignments


def brute_force_marginals(cost, gate, miss):
    """Every joint event by itertools.product, weights exp(-cost), normalised."""
    t, m = cost.shape
    options = [[-1] + [j for j in range(m) if gate[i, j]] for i in range(t)]
    beta = np.zeros((t, m))
    beta0 = np.zeros(t)
    total = 0.0
    for ev in itertools.product(*options):
        used = [j for j in ev if j >= 0]
        if len(used) != len(set(used)):
            continue
        w = np.exp(-sum(cost[i, j] if j >= 0 else miss[i] for i, j in enumerate(ev)))
        total += w
        for i, j in enumerate(ev):
            if j >= 0:
                beta[i, j] += w
            else:
                beta0[i] += w
    return beta / total, beta0 / total


def random_problem(rng, t, m, density=0.6):
    cost = rng.uniform(0.0, 4.0, (t, m))
    gate = rng.random((t, m)) < density
    miss = rng.uniform(0.5, 3.0, t)
    return cost, gate, miss


@pytest.mark.parametrize("seed", range(12))
def test_exact_marginals_equal_brute_force(seed):
    rng = np.random.default_rng(seed)
    t, m = rng.integers(1, 6), rng.integers(1, 7)
    cost, gate, miss = random_problem(rng, t, m)
    b, b0 = exact_cluster(cost, gate, miss)
    rb, rb0 = brute_force_marginals(cost, gate, miss)
    np.testing.assert_allclose(b, rb, atol=1e-12, rtol=0)
    np.testing.assert_allclose(b0, rb0, atol=1e-12, rtol=0)
    np.testing.assert_allclose(b.sum(1) + b0, 1.0, atol=1e-12)
    assert (b.sum(0) <= 1 + 1e-12).all()


@pytest.mark.parametrize("seed", range(6))
def test_full_jpda_with_clusters_equals_brute_force_on_the_whole_problem(seed):
    # clustering + the single-track closed form must not change the answer
    rng = np.random.default_rng(100 + seed)
    cost, gate, miss = random_problem(rng, 6, 7, density=0.25)
    b, b0 = jpda_marginals(cost, gate, miss, m_best=None)
    rb, rb0 = brute_force_marginals(cost, gate, miss)
    np.testing.assert_allclose(b, rb, atol=1e-12, rtol=0)
    np.testing.assert_allclose(b0, rb0, atol=1e-12, rtol=0)


def test_mbest_with_m_large_equals_exact():
    rng = np.random.default_rng(7)
    cost, gate, miss = random_problem(rng, 4, 5)
    n_events = len(enumerate_events(gate))
    b, b0 = mbest_cluster(cost, gate, miss, m_best=n_events + 10)
    e, e0 = exact_cluster(cost, gate, miss)
    np.testing.assert_allclose(b, e, atol=1e-12)
    np.testing.assert_allclose(b0, e0, atol=1e-12)
    # forced through the dispatcher as well
    b2, _ = jpda_marginals(cost, gate, miss, m_best=n_events, method="mbest")
    np.testing.assert_allclose(b2, e, atol=1e-12)


def test_mbest_with_few_events_is_close_for_a_peaked_problem():
    cost = np.array([[0.1, 5.0], [5.0, 0.2]])
    gate = np.ones((2, 2), bool)
    miss = np.array([4.0, 4.0])
    b, _ = mbest_cluster(cost, gate, miss, m_best=3)
    e, _ = exact_cluster(cost, gate, miss)
    assert np.abs(b - e).max() < 0.05


def brute_force_assignments(cost):
    n, m = cost.shape
    out = []
    for cols in itertools.permutations(range(m), n):
        c = sum(cost[i, j] for i, j in enumerate(cols))
        if np.isfinite(c):
            out.append((c, cols))
    return sorted(out)


@pytest.mark.parametrize("seed", range(8))
def test_murty_k_best_equals_sorted_brute_force(seed):
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(1, 5)), int(rng.integers(4, 7))
    cost = rng.uniform(0, 10, (n, m))
    cost[rng.random((n, m)) < 0.2] = np.inf
    ref = brute_force_assignments(cost)
    costs, assn = k_best_assignments(cost, 15)
    assert len(costs) == min(15, len(ref))
    np.testing.assert_allclose(costs, [c for c, _ in ref[: len(costs)]], atol=1e-9)
    for c, a in zip(costs, assn, strict=True):
        assert np.isclose(cost[np.arange(n), a].sum(), c)
    assert len({tuple(a) for a in assn}) == len(assn)


def test_murty_infeasible_gives_nothing():
    cost = np.array([[np.inf, np.inf], [0.0, 1.0]])
    costs, assn = k_best_assignments(cost, 3)
    assert len(costs) == 0 and assn.shape == (0, 2)


def test_clusters_are_connected_components():
    gate = np.zeros((4, 5), bool)
    gate[0, 0] = gate[1, 0] = gate[1, 1] = True  # tracks 0, 1 share detection 0
    gate[2, 3] = True
    cl = gate_clusters(gate)
    assert cl.track_label[0] == cl.track_label[1] != cl.track_label[2]
    assert cl.track_label[3] not in (cl.track_label[0], cl.track_label[2])
    assert cl.det_label.tolist()[:2] == [cl.track_label[0]] * 2
    assert cl.det_label[2] == -1 and cl.det_label[4] == -1
    assert cl.det_label[3] == cl.track_label[2]
    assert cl.multi.tolist() == [cl.track_label[0]]


def test_hungarian_on_marginals_with_p_assn():
    beta = np.array([[0.6, 0.4], [0.4, 0.0]])
    cl = gate_clusters(beta > 0)
    # the max-sum assignment is (0,1),(1,0) = 0.8; neither pair reaches 0.5
    t, d = hungarian_matches(beta, 0.5, cl)
    assert t.tolist() == [] and d.tolist() == []
    t, d = hungarian_matches(beta, 0.3, cl)
    assert sorted(zip(t.tolist(), d.tolist(), strict=True)) == [(0, 1), (1, 0)]


@pytest.mark.parametrize("seed", range(5))
def test_dense_closure_clusters_equal_csgraph_components(seed):
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    rng = np.random.default_rng(seed)
    T, M = 30, 35
    gate = rng.random((T, M)) < 0.04
    cl = gate_clusters(gate)
    ti, dj = np.nonzero(gate)
    g = coo_matrix((np.ones(len(ti)), (ti, T + dj)), shape=(T + M, T + M))
    _, lab = connected_components(g, directed=False)
    # same partition of the tracks
    same_ours = cl.track_label[:, None] == cl.track_label[None, :]
    same_ref = lab[:T, None] == lab[None, :T]
    assert (same_ours == same_ref).all()
    gated = gate.any(0)
    for j in np.nonzero(gated)[0]:
        t = np.nonzero(gate[:, j])[0][0]
        assert cl.det_label[j] == cl.track_label[t]
    assert (cl.det_label[~gated] == -1).all()
