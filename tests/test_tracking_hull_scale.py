"""kalman.hull_scale_2d: the 2D measurement as the projected hull scaled about its centre."""

from __future__ import annotations

import numpy as np
import pytest

from tracking.box_models import CylindricalBoxModel, ScaledHullModel, hull_scale_matrix
from tracking.config import ConfigError, TrackerConfig
from tracking.geometry.projection import CylindricalCamera
from tracking.geometry.transforms import RigidTransform
from tracking.tracker import Tracker
from tracking.types import Detections3D, FrameInput


def panorama():
    return CylindricalBoxModel(
        CylindricalCamera(1128, 144, 144.877, 62.815, RigidTransform.identity())
    )


def test_scale_matrix_by_hand():
    A = hull_scale_matrix(0.5, 0.9)
    np.testing.assert_allclose(A @ [0.0, 0.0, 10.0, 20.0], [2.5, 1.0, 7.5, 19.0])
    np.testing.assert_array_equal(hull_scale_matrix(1.0, 1.0), np.eye(4))


def test_scaled_hull_keeps_the_centre_and_scales_the_size():
    inner = panorama()
    model = ScaledHullModel(inner, 0.5, 0.8)
    boxes = np.array([[4.0, 1.0, 0.0, 0.6, 0.6, 1.7, 0.3], [-3.0, -5.0, 0.2, 0.7, 0.5, 1.8, -1.0]])
    h0, _ = inner.project(boxes)
    h1, _ = model.project(boxes)
    np.testing.assert_allclose(h1[:, 0] + h1[:, 2], h0[:, 0] + h0[:, 2])
    np.testing.assert_allclose(h1[:, 2] - h1[:, 0], 0.5 * (h0[:, 2] - h0[:, 0]))
    np.testing.assert_allclose(h1[:, 3] - h1[:, 1], 0.8 * (h0[:, 3] - h0[:, 1]))


def test_scaled_jacobian_against_finite_differences():
    rng = np.random.default_rng(3)
    n = 12
    ang = rng.uniform(-3.0, 3.0, n)
    r = rng.uniform(3, 15, n)
    pos = np.column_stack([r * np.cos(ang), r * np.sin(ang), rng.uniform(-0.3, 0.3, n)])
    boxes = np.column_stack([pos, rng.uniform(0.4, 1.0, (n, 3)), rng.uniform(-3, 3, n)])
    model = ScaledHullModel(panorama(), 0.55, 0.75)
    hull, _, J = model.hull_and_jacobian(boxes)
    np.testing.assert_allclose(hull, model.project(boxes)[0])
    eps = 1e-6
    for k in range(7):
        d = np.zeros(7)
        d[k] = eps
        num = model.residual(model.project(boxes + d)[0], model.project(boxes - d)[0]) / (2 * eps)
        np.testing.assert_allclose(J[:, :, k], num, rtol=1e-5, atol=1e-4)
    assert (hull[:, 0] >= 0).all() and (hull[:, 0] < 1128).all()


def test_bad_scales_and_lengths_are_rejected():
    with pytest.raises(ValueError, match="scales must be > 0"):
        ScaledHullModel(panorama(), 0.0, 1.0)
    with pytest.raises(ConfigError, match="hull_scale_2d: expected 2 values"):
        TrackerConfig().override({"kalman.hull_scale_2d": [0.5]})


def test_tracker_wraps_the_model_only_when_scaled():
    assert isinstance(Tracker(TrackerConfig(), panorama()).box_model, CylindricalBoxModel)
    cfg = TrackerConfig().override({"kalman.hull_scale_2d": [0.5, 0.9]})
    tr = Tracker(cfg, panorama())
    assert isinstance(tr.box_model, ScaledHullModel)
    # a person 5 m ahead whose detector box is the scaled hull: the 2D update leaves it in place
    box = np.array([[5.0, 0.0, 0.0, 0.6, 0.6, 1.7, 0.0]])
    b2 = tr.box_model.project(box)[0]
    for f in range(4):
        out = tr.step(FrameInput(f, Detections3D(box, np.ones(1), b2)))
    np.testing.assert_allclose(out.boxes[0, :3], box[0, :3], atol=1e-6)
