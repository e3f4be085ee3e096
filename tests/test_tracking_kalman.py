"""Kalman/PDA update golden values and the 2D box Jacobians against finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from tracking import kalman
from tracking.box_models import CylindricalBoxModel, PinholeBoxModel, corner_state_jacobian
from tracking.geometry.boxes import KITTI_CAM_TO_GROUND, box3d_corners
from tracking.geometry.projection import CylindricalCamera, PinholeCamera
from tracking.geometry.transforms import RigidTransform

KITTI_P2 = np.array(
    [
        [721.5377, 0.0, 609.5593, 44.85728],
        [0.0, 721.5377, 172.854, 0.2163791],
        [0, 0, 1, 0.002745884],
    ]
)


def kitti_model():
    cam = PinholeCamera(KITTI_P2, 1242, 375, RigidTransform(KITTI_CAM_TO_GROUND.T, np.zeros(3)))
    return PinholeBoxModel(cam)


def jrdb_model():
    cam = CylindricalCamera(3760, 480, 482.924, 209.383, RigidTransform.identity())
    return CylindricalBoxModel(cam)


def test_pda_update_one_track_one_detection_by_hand():
    # P = I, R = I, H = [I7 0]: S = 2 I, K = 0.5 on the 7 box dims.
    x = np.zeros((1, 9))
    P = np.eye(9)[None]
    H = kalman.H3D[None]
    nu = np.zeros((1, 7))
    nu[0, 0] = 1.0
    xa, Pa = kalman.pda_update(
        x, P, H, np.eye(7), nu, np.array([0]), np.array([1.0]), np.array([0.0])
    )
    assert xa[0, 0] == pytest.approx(0.5, abs=1e-15)
    np.testing.assert_allclose(np.diag(Pa[0]), [0.5] * 7 + [1.0, 1.0], atol=1e-15)
    # beta = 0.6, beta0 = 0.4: x += 0.3 nu; P = I - 0.6 * 0.5 I + 0.25 * (0.6 - 0.36) nu nu^T
    xb, Pb = kalman.pda_update(
        x, P, H, np.eye(7), nu, np.array([0]), np.array([0.6]), np.array([0.4])
    )
    assert xb[0, 0] == pytest.approx(0.3, abs=1e-15)
    assert Pb[0, 0, 0] == pytest.approx(0.7 + 0.06, abs=1e-15)
    assert Pb[0, 1, 1] == pytest.approx(0.7, abs=1e-15)
    assert Pb[0, 7, 7] == pytest.approx(1.0, abs=1e-15)


def test_pda_update_with_beta_one_is_the_kalman_update():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(9, 9))
    P = (A @ A.T + np.eye(9))[None]
    x = rng.normal(size=(1, 9))
    R = np.diag(rng.uniform(0.1, 1, 7))
    z = rng.normal(size=7)
    H = kalman.H3D
    S = H @ P[0] @ H.T + R
    K = P[0] @ H.T @ np.linalg.inv(S)
    nu = (z - H @ x[0])[None]
    xk, Pk = kalman.pda_update(
        x, P, H[None], R, nu, np.array([0]), np.array([1.0]), np.array([0.0])
    )
    np.testing.assert_allclose(xk[0, :6], (x[0] + K @ nu[0])[:6], atol=1e-12)
    np.testing.assert_allclose(Pk[0], (np.eye(9) - K @ H) @ P[0], atol=1e-12)


def test_constant_velocity_predict():
    x = np.array([[1.0, 2.0, 0, 1, 1, 1, 0, 3.0, -1.0]])
    P = np.eye(9)[None]
    F = kalman.transition(0.1)
    xp, Pp = kalman.predict(x, P, F, np.zeros((9, 9)))
    np.testing.assert_allclose(xp[0, :2], [1.3, 1.9])
    assert Pp[0, 0, 7] == pytest.approx(0.1)


def test_heading_flip_and_wrap():
    x = np.zeros((3, 9))
    x[:, 6] = [3.0, 0.0, -3.0]
    z = np.zeros((3, 7))
    z[:, 6] = [-3.0, np.pi - 0.1, 3.0]
    nu = kalman.innovation_3d(z, x, heading_flip=True)
    np.testing.assert_allclose(nu[:, 6], [2 * np.pi - 6.0, -0.1, 6.0 - 2 * np.pi], atol=1e-12)
    nu = kalman.innovation_3d(z, x, heading_flip=False)
    np.testing.assert_allclose(
        nu[:, 6], [2 * np.pi - 6.0, np.pi - 0.1, 6.0 - 2 * np.pi], atol=1e-12
    )


def numeric(f, boxes, eps=1e-6):
    out = np.zeros((len(boxes), 4, 9))
    for k in range(7):
        d = np.zeros(7)
        d[k] = eps
        out[:, :, k] = (f(boxes + d) - f(boxes - d)) / (2 * eps)
    return out


def test_corner_jacobian_against_finite_differences():
    rng = np.random.default_rng(1)
    boxes = np.column_stack(
        [rng.normal(0, 5, (5, 3)), rng.uniform(0.5, 4, (5, 3)), rng.uniform(-3, 3, 5)]
    )
    J = corner_state_jacobian(boxes)
    eps = 1e-6
    for k in range(7):
        d = np.zeros(7)
        d[k] = eps
        num = (box3d_corners(boxes + d) - box3d_corners(boxes - d)) / (2 * eps)
        np.testing.assert_allclose(J[..., k], num, atol=1e-7)
    assert (J[..., 7:] == 0).all()


@pytest.mark.parametrize("which", ["pinhole", "cylindrical"])
def test_hull_jacobian_against_finite_differences(which):
    rng = np.random.default_rng(2)
    n = 20
    if which == "pinhole":
        model = kitti_model()
        pos = np.column_stack(
            [rng.uniform(8, 40, n), rng.uniform(-6, 6, n), rng.uniform(-1, 0.5, n)]
        )
    else:
        model = jrdb_model()
        ang = rng.uniform(-np.pi, np.pi, n)
        r = rng.uniform(3, 15, n)
        pos = np.column_stack([r * np.cos(ang), r * np.sin(ang), rng.uniform(-0.5, 0.5, n)])
    boxes = np.column_stack([pos, rng.uniform(0.5, 4, (n, 3)), rng.uniform(-3, 3, n)])
    J = model.jacobian(boxes)
    num = numeric(lambda b: model.project(b)[0], boxes)
    np.testing.assert_allclose(J[..., :7], num[..., :7], rtol=1e-5, atol=1e-4)
    assert np.abs(J).max() > 1.0  # not trivially zero


def test_cylindrical_residual_wraps_at_the_seam():
    model = jrdb_model()
    r = model.residual(np.array([[5.0, 0, 3765.0, 10]]), np.array([[3755.0, 0, 3770.0, 10]]))
    np.testing.assert_allclose(r, [[10.0, 0, -5.0, 0]])


@pytest.mark.parametrize("make", [kitti_model, jrdb_model])
def test_hull_and_jacobian_equal_the_separate_calls(make):
    model = make()
    rng = np.random.default_rng(3)
    boxes = np.column_stack(
        [
            rng.uniform(5, 20, 6),
            rng.uniform(-3, 3, 6),
            rng.uniform(-1, 0, 6),
            rng.uniform(0.5, 4, (6, 3)),
            rng.uniform(-3, 3, 6),
        ]
    )
    hull, ok, J = model.hull_and_jacobian(boxes)
    h2, ok2 = model.project(boxes)
    np.testing.assert_allclose(hull, h2, atol=1e-9)
    np.testing.assert_array_equal(ok, ok2)
    np.testing.assert_allclose(J, model.jacobian(boxes), atol=1e-12)
