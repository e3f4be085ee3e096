"""Pairwise costs equal the diagonal of the shared N x M overlap functions."""

from __future__ import annotations

import numpy as np

from tracking.costs import appearance_cost, iou2d_cost, iou3d_cost
from tracking.geometry.iou import iou2d, iou3d_equal_yaw


def test_pair_costs_match_the_matrix_versions():
    rng = np.random.default_rng(0)
    a = np.column_stack(
        [rng.normal(0, 1, (40, 3)), rng.uniform(0.5, 2, (40, 3)), rng.uniform(-3, 3, 40)]
    )
    b = a + np.column_stack(
        [rng.normal(0, 0.5, (40, 3)), rng.normal(0, 0.1, (40, 3)), rng.normal(0, 1, 40)]
    )
    b[:, 3:6] = np.abs(b[:, 3:6]) + 0.1
    np.testing.assert_allclose(1 - iou3d_cost(a, b), np.diag(iou3d_equal_yaw(a, b)), atol=1e-12)
    x = np.column_stack([rng.uniform(0, 100, (40, 2)), rng.uniform(0, 100, (40, 2)) + 100])
    y = x + rng.normal(0, 20, x.shape)
    np.testing.assert_allclose(1 - iou2d_cost(x, y), np.diag(iou2d(x, y)), atol=1e-12)


def test_touching_boxes_have_zero_overlap_and_no_crash():
    a = np.array([[0.0, 0.0, 0.0, 0.8, 0.6, 1.7, 0.0]])
    b = np.array([[0.0, 0.6, 0.0, 0.8, 0.6, 1.7, 0.0]])  # footprints share an edge exactly
    assert iou3d_cost(a, b)[0] == 1.0
    assert iou3d_cost(a, a)[0] == 0.0


def test_appearance_cost_is_squared_l2():
    f = np.array([[1.0, 0.0], [0.0, 1.0]])
    g = np.array([[1.0, 0.0], [1.0, 0.0]])
    np.testing.assert_allclose(appearance_cost(f, g), [0.0, 2.0])
