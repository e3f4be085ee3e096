import numpy as np
import pytest

from tracking.geometry.boxes import (
    BoxError,
    as_boxes3d,
    box3d_corners,
    ground_to_kitti_camera,
    kitti_camera_to_ground,
    points_in_boxes3d,
)
from tracking.geometry.projection import (
    CylindricalCamera,
    PinholeCamera,
    project_boxes3d_cylindrical,
)
from tracking.geometry.transforms import RigidTransform, rot_z


def test_corners_of_a_rotated_box_are_exact():
    box = np.array([[1.0, 2.0, 3.0, 4.0, 2.0, 1.0, np.pi / 2]])
    c = box3d_corners(box)[0]
    # yaw 90 deg: length runs along +y
    np.testing.assert_allclose(c[0], [1.0 - 1.0, 2.0 + 2.0, 2.5], atol=1e-12)
    np.testing.assert_allclose(c[6], [1.0 + 1.0, 2.0 - 2.0, 3.5], atol=1e-12)


def test_kitti_camera_ground_round_trip_and_heading():
    rng = np.random.default_rng(0)
    k = np.column_stack(
        [rng.uniform(1, 3, (50, 3)), rng.normal(0, 10, (50, 3)), rng.uniform(-np.pi, np.pi, 50)]
    )
    back = ground_to_kitti_camera(kitti_camera_to_ground(k))
    np.testing.assert_allclose(back[:, :6], k[:, :6], atol=1e-12)
    np.testing.assert_allclose(np.cos(back[:, 6] - k[:, 6]), 1.0, atol=1e-12)
    # ry = 0: the length runs along +x of the camera (= -y of the ground frame)
    g = kitti_camera_to_ground(np.array([[1.5, 1.6, 4.0, 2.0, 1.7, 20.0, 0.0]]))[0]
    np.testing.assert_allclose(
        g, [20.0, -2.0, 1.5 / 2 - 1.7, 4.0, 1.6, 1.5, -np.pi / 2], atol=1e-12
    )


def test_points_in_boxes_matches_corner_hull():
    box = np.array([[0.0, 0.0, 0.0, 2.0, 1.0, 1.0, 0.3]])
    pts = np.array([[0.0, 0.0, 0.0], [0.9 * np.cos(0.3), 0.9 * np.sin(0.3), 0.4], [0.0, 0.0, 0.6]])
    assert points_in_boxes3d(pts, box).tolist() == [[True, True, False]]


def test_bad_boxes_name_row_and_field():
    with pytest.raises(BoxError, match=r"row 1 field 'w' must be > 0"):
        as_boxes3d(np.array([[0, 0, 0, 1, 1, 1, 0], [0, 0, 0, 1, -1, 1, 0]]), "labels")
    with pytest.raises(BoxError, match=r"row 0 field 'yaw' is nan"):
        as_boxes3d(np.array([[0, 0, 0, 1, 1, 1, np.nan]]))


def _numeric_jacobian(f, pts, eps=1e-6):
    out = np.zeros((len(pts), 2, 3))
    for k in range(3):
        d = np.zeros(3)
        d[k] = eps
        out[:, :, k] = (f(pts + d) - f(pts - d)) / (2 * eps)
    return out


def test_pinhole_jacobian_matches_finite_differences():
    P = np.array([[721.5, 0, 609.6, 44.9], [0, 721.5, 172.9, 0.2], [0, 0, 1, 0.003]])
    to_cam = RigidTransform(np.array([[0.0, -1, 0], [0, 0, -1], [1, 0, 0]]), np.zeros(3))
    cam = PinholeCamera(P, 1242, 375, to_cam)
    pts = np.random.default_rng(1).uniform([5, -5, -2], [40, 5, 2], (20, 3))
    num = _numeric_jacobian(lambda p: cam.project(p)[0], pts)
    np.testing.assert_allclose(cam.jacobian(pts), num, rtol=1e-6, atol=1e-6)


def test_cylindrical_projection_and_jacobian():
    cam = CylindricalCamera(
        3760, 480, 482.924, 209.383, RigidTransform(rot_z(0.1), np.array([0.0, 0, -0.2]))
    )
    pts = np.random.default_rng(2).uniform([-10, -10, -1], [10, 10, 2], (50, 3))
    num = _numeric_jacobian(lambda p: cam.project(p)[0], pts)
    np.testing.assert_allclose(cam.jacobian(pts), num, rtol=1e-5, atol=1e-5)
    plain = CylindricalCamera(3760, 480, 482.924, 209.383)
    uv, _ = plain.project(np.array([[5.0, 0, 0], [0, 5.0, 0], [0, -5.0, 0]]))
    # ahead -> centre column; left (+y) -> quarter width; right -> three quarters
    np.testing.assert_allclose(uv[:, 0], [1880.0, 940.0, 2820.0])
    np.testing.assert_allclose(uv[:, 1], [209.383] * 3)


def test_cylindrical_box_across_the_seam_is_contiguous():
    cam = CylindricalCamera(3760, 480, 482.924, 209.383)
    behind = np.array([[-5.0, 0.0, 0.0, 0.6, 0.6, 1.7, 0.0]])
    x1, _, x2, _ = project_boxes3d_cylindrical(cam, behind)[0]
    assert 0 <= x1 < 3760 < x2 and x2 - x1 < 200


def test_observation_angle_is_ry_minus_the_ray_angle_wrapped():
    from tracking.geometry.boxes import observation_angle

    # [h, w, l, x, y, z, ry]: straight ahead alpha = ry; 45 degrees to the right, alpha = ry - pi/4
    k = np.array([[1.5, 1.6, 4.0, 0.0, 1.0, 10.0, 0.3], [1.5, 1.6, 4.0, 5.0, 1.0, 5.0, -3.0]])
    np.testing.assert_allclose(observation_angle(k), [0.3, -3.0 - np.pi / 4 + 2 * np.pi])


def test_box_point_counts_match_a_loop_and_ignore_the_point_order():
    from tracking.geometry.boxes import box_point_counts

    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(-4, 4, (500, 3)), rng.uniform(0, 1, 500)])
    boxes = np.array([[0.0, 0, 0, 2, 1, 1.8, 0.4], [2.0, -1, 0.5, 1, 1, 1, -1.0]])
    slow = [
        sum(
            abs(np.cos(b[6]) * (p[0] - b[0]) + np.sin(b[6]) * (p[1] - b[1])) <= b[3] / 2
            and abs(-np.sin(b[6]) * (p[0] - b[0]) + np.cos(b[6]) * (p[1] - b[1])) <= b[4] / 2
            and abs(p[2] - b[2]) <= b[5] / 2
            for p in pts
        )
        for b in boxes
    ]
    assert box_point_counts(pts, boxes).tolist() == slow and min(slow) > 0
    assert box_point_counts(pts[::-1], boxes).tolist() == slow
    assert box_point_counts(np.zeros((0, 4)), boxes).tolist() == [0, 0]
