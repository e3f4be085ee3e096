"""Aligned-ReID distances and losses: the DP shortest path against an obvious recursion, hand
values, batch-hard mining."""

from __future__ import annotations

import functools

import numpy as np
import pytest
import torch

from models.reid.distances import (
    aligned_local_distance,
    aligned_local_distance_matrix,
    euclidean_distances,
    shortest_path_length,
    stripe_distances,
)
from models.reid.losses import ReIDLossWeights, aligned_reid_loss, batch_hard_pairs
from models.reid.model import ReIDOutput


def slow_shortest_path(matrix: list[list[float]]) -> float:
    """Every monotone path, by plain recursion."""

    @functools.cache
    def best(i: int, j: int) -> float:
        if i == 0 and j == 0:
            return matrix[0][0]
        options = []
        if i > 0:
            options.append(best(i - 1, j))
        if j > 0:
            options.append(best(i, j - 1))
        return matrix[i][j] + min(options)

    return best(len(matrix) - 1, len(matrix[0]) - 1)


def test_shortest_path_hand_value():
    # right-then-down costs 1 + 5 + 1 = 7, down-then-right 1 + 2 + 1 = 4
    assert shortest_path_length(torch.tensor([[1.0, 5.0], [2.0, 1.0]])).item() == 4.0
    d = torch.tensor([[0.1, 0.9, 0.9], [0.9, 0.1, 0.9], [0.9, 0.9, 0.1]])
    assert shortest_path_length(d).item() == pytest.approx(0.1 + 0.9 + 0.1 + 0.9 + 0.1)


def test_shortest_path_matches_recursion_on_random_matrices():
    rng = np.random.default_rng(3)
    batch = torch.from_numpy(rng.uniform(0, 1, size=(40, 6, 5)))
    fast = shortest_path_length(batch).numpy()
    slow = [slow_shortest_path(m.tolist()) for m in batch.numpy()]
    np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-12)


def test_stripe_distance_is_tanh_half_of_euclidean():
    a = torch.tensor([[[0.0, 0.0], [3.0, 4.0]]])
    b = torch.tensor([[[0.0, 0.0]]])
    d = stripe_distances(a, b)
    assert d.shape == (1, 2, 1)
    assert d[0, 1, 0].item() == pytest.approx((np.exp(5.0) - 1) / (np.exp(5.0) + 1))
    assert d[0, 0, 0].item() == pytest.approx(0.0, abs=1e-5)


def test_local_distance_matrix_matches_pairwise_loop():
    torch.manual_seed(0)
    a, b = torch.randn(4, 5, 3), torch.randn(3, 5, 3)
    matrix = aligned_local_distance_matrix(a, b)
    for i in range(4):
        for j in range(3):
            pair = aligned_local_distance(a[i : i + 1], b[j : j + 1])[0]
            slow = slow_shortest_path(stripe_distances(a[i : i + 1], b[j : j + 1])[0].tolist())
            assert matrix[i, j].item() == pytest.approx(pair.item(), abs=1e-6)
            assert matrix[i, j].item() == pytest.approx(slow, abs=1e-6)


def test_euclidean_distances():
    a = torch.tensor([[0.0, 0.0], [3.0, 4.0]])
    np.testing.assert_allclose(euclidean_distances(a, a).numpy(), [[0, 5], [5, 0]], atol=1e-5)


def test_batch_hard_pairs_hand_case():
    # points on a line: 0, 1 (id 0), 3, 7 (id 1)
    x = torch.tensor([[0.0], [1.0], [3.0], [7.0]])
    labels = torch.tensor([0, 0, 1, 1])
    pos, neg = batch_hard_pairs(euclidean_distances(x, x), labels)
    assert pos.tolist() == [1, 0, 3, 2]
    assert neg.tolist() == [2, 2, 1, 1]


def test_batch_hard_needs_two_identities():
    x = torch.zeros(3, 2)
    with pytest.raises(ValueError, match="two identities"):
        batch_hard_pairs(euclidean_distances(x, x), torch.zeros(3, dtype=torch.long))


def test_loss_terms_and_gradient():
    torch.manual_seed(1)
    output = ReIDOutput(
        torch.randn(6, 8, requires_grad=True),
        torch.randn(6, 4, 5, requires_grad=True),
        torch.randn(6, 3, requires_grad=True),
    )
    labels = torch.tensor([0, 0, 1, 1, 2, 2])
    terms = aligned_reid_loss(output, labels, ReIDLossWeights())
    assert set(terms) == {"triplet_global", "triplet_local", "identity", "loss"}
    expected = terms["triplet_global"] + terms["triplet_local"] + terms["identity"]
    assert terms["loss"].item() == pytest.approx(expected.item())
    terms["loss"].backward()
    assert output.local_features.grad is not None and output.local_features.grad.abs().sum() > 0
    local = aligned_reid_loss(output, labels, ReIDLossWeights(local_mining="local"))
    assert torch.isfinite(local["loss"])
    with pytest.raises(ValueError, match="local_mining"):
        aligned_reid_loss(output, labels, ReIDLossWeights(local_mining="nope"))
