"""Frustum extraction shared by F-PointNet training data and the inference-time detection block."""

import numpy as np
import pytest

from tracking.geometry.boxes import KITTI_CAM_TO_GROUND, points_in_boxes3d
from tracking.geometry.frustum import (
    FrustumError,
    extract_frustum,
    frustum_angle,
    frustum_mask,
    rotate_boxes_z,
    rotate_points_z,
    sample_fixed_count,
)
from tracking.geometry.projection import (
    CylindricalCamera,
    PinholeCamera,
    project_boxes3d_cylindrical,
    project_boxes3d_pinhole,
)
from tracking.geometry.transforms import RigidTransform, rot_z

K = np.array([[700.0, 0, 600.0, 0.0], [0, 700.0, 180.0, 0.0], [0, 0, 1.0, 0.0]])
GROUND_TO_CAM = RigidTransform(KITTI_CAM_TO_GROUND.T, np.zeros(3))


def _pinhole(P=K):
    return PinholeCamera(P, 1242, 375, GROUND_TO_CAM)


def _panorama():
    return CylindricalCamera(
        3760, 480, 482.924, 209.383, RigidTransform(rot_z(0.1), np.array([0.0, 0.0, -0.2]))
    )


def _box_cloud(box, n, rng):
    """n points uniformly inside one canonical box."""
    local = rng.uniform(-0.5, 0.5, (n, 3)) * box[3:6]
    xy = local[:, :2] @ rot_z(box[6])[:2, :2].T
    return np.column_stack([xy + box[:2], local[:, 2] + box[2]])


def test_pinhole_angle_is_the_azimuth_of_the_pixels_ray():
    cam = _pinhole()
    point = np.array([[15.0, 4.0, 0.5]])
    uv, _ = cam.project(point)
    box = np.array([uv[0, 0] - 10, uv[0, 1] - 20, uv[0, 0] + 10, uv[0, 1] + 20])
    assert frustum_angle(cam, box) == pytest.approx(np.arctan2(4.0, 15.0), abs=1e-12)


def test_pinhole_angle_ignores_the_cameras_offset_along_the_ray():
    # KITTI's P2 carries a small translation: the angle is the ray's direction, not its origin's
    P = K.copy()
    P[:, 3] = [45.76, -0.345, 0.005]
    cam = _pinhole(P)
    a, b = np.array([[10.0, 3.0, 0.2]]), np.array([[30.0, 9.0, 0.6]])
    uv_a, _ = cam.project(a)
    uv_b, _ = cam.project(b)
    # both points lie on one pixel ray only when they project to the same pixel
    ray_cam = np.linalg.inv(P[:, :3]) @ (np.array([*uv_a[0], 1.0]) * 20.0 - P[:, 3])
    box = np.array([uv_a[0, 0] - 5, uv_a[0, 1] - 5, uv_a[0, 0] + 5, uv_a[0, 1] + 5])
    d = KITTI_CAM_TO_GROUND @ (
        np.linalg.inv(P[:, :3]) @ (np.array([*uv_a[0], 1.0]) * 30.0 - P[:, 3]) - ray_cam
    )
    assert frustum_angle(cam, box) == pytest.approx(np.arctan2(d[1], d[0]), abs=1e-12)
    assert not np.allclose(uv_a, uv_b)


def test_panorama_angle_is_the_points_azimuth_in_the_base_frame():
    cam = _panorama()
    for azimuth in (-3.0, -1.2, 0.0, 0.7, 2.9):
        point = np.array([[6.0 * np.cos(azimuth), 6.0 * np.sin(azimuth), 0.3]])
        uv, _ = cam.project(point)
        box = np.array([uv[0, 0] - 4, uv[0, 1] - 30, uv[0, 0] + 4, uv[0, 1] + 30])
        assert np.cos(frustum_angle(cam, box) - azimuth) == pytest.approx(1.0, abs=1e-12)


def test_panorama_frustum_across_the_seam_keeps_both_sides():
    cam = _panorama()
    # the seam lies behind the cylinder frame's origin: base azimuth pi - 0.1
    seam = np.pi - 0.1
    box3d = np.array([5.0 * np.cos(seam), 5.0 * np.sin(seam), 0.0, 0.6, 0.6, 1.7, 0.0])
    # the box straddles the seam; its 2D box continues past the right edge
    box2d = project_boxes3d_cylindrical(cam, box3d[None])[0]
    assert box2d[2] > cam.width > box2d[0]
    rng = np.random.default_rng(0)
    cloud = np.vstack([_box_cloud(box3d, 200, rng), rng.uniform(-20, 20, (500, 3))])
    mask = frustum_mask(cam, cloud, box2d)
    assert mask[:200].all()
    u, _ = cam.project(cloud[:200])
    assert (u[:, 0] < 100).any() and (u[:, 0] > cam.width - 100).any()
    frustum = extract_frustum(cam, cloud, box2d, 256, np.random.default_rng(1))
    # rotated to the centre view, the object lies on +x
    centre = frustum.points[:, :2].mean(axis=0)
    assert centre[0] > 4.5 and abs(centre[1]) < 0.3
    assert np.cos(frustum.angle - seam) == pytest.approx(1.0, abs=1e-3)


def test_extract_pinhole_frustum_recovers_the_object_and_keeps_extra_channels():
    cam = _pinhole()
    box3d = np.array([18.0, -3.0, -0.8, 0.8, 0.6, 1.7, 0.4])
    rng = np.random.default_rng(2)
    obj = _box_cloud(box3d, 300, rng)
    clutter = rng.uniform([2, -30, -2], [60, 30, 2], (3000, 3))
    cloud = np.column_stack([np.vstack([obj, clutter]), np.arange(3300.0)])
    box2d, ok = project_boxes3d_pinhole(cam, box3d[None])
    assert ok[0]
    fr = extract_frustum(cam, cloud, box2d[0], 1024, np.random.default_rng(3))
    assert fr.points.shape == (1024, 4)
    # every object point is seen; the intensity channel travels with its point
    assert set(range(300)) <= set(fr.indices.tolist())
    np.testing.assert_array_equal(fr.points[:, 3], cloud[fr.indices, 3])
    # rotating back recovers the input xyz exactly
    np.testing.assert_allclose(rotate_points_z(fr.points, fr.angle)[:, :3], cloud[fr.indices, :3])
    # the box rotated into the frustum frame still holds its points
    box_f = rotate_boxes_z(box3d[None], -fr.angle)
    inside = points_in_boxes3d(fr.points[:, :3], box_f)[0]
    np.testing.assert_array_equal(inside, points_in_boxes3d(cloud[fr.indices, :3], box3d[None])[0])
    assert abs(box_f[0, 1]) < 0.2 and box_f[0, 0] > 17


def test_frustum_with_too_few_points_is_none_and_bad_boxes_raise():
    cam = _pinhole()
    cloud = np.array([[10.0, 0.0, 0.0]])
    assert (
        extract_frustum(cam, cloud, np.array([0.0, 0.0, 5.0, 5.0]), 8, np.random.default_rng(0))
        is None
    )
    with pytest.raises(FrustumError, match="x2>x1"):
        extract_frustum(cam, cloud, np.array([10.0, 0.0, 5.0, 5.0]), 8, np.random.default_rng(0))
    with pytest.raises(FrustumError, match="finite"):
        frustum_angle(cam, np.array([np.nan, 0.0, 5.0, 5.0]))
    with pytest.raises(FrustumError, match="xyz first"):
        extract_frustum(
            cam, np.zeros((5, 2)), np.array([0.0, 0.0, 5.0, 5.0]), 8, np.random.default_rng(0)
        )


def test_sample_fixed_count():
    rng = np.random.default_rng(0)
    idx = sample_fixed_count(100, 30, rng)
    assert len(idx) == 30 and len(set(idx.tolist())) == 30 and idx.max() < 100
    idx = sample_fixed_count(5, 12, rng)
    assert len(idx) == 12 and set(idx.tolist()) == set(range(5))
    np.testing.assert_array_equal(
        sample_fixed_count(50, 10, np.random.default_rng(7)),
        sample_fixed_count(50, 10, np.random.default_rng(7)),
    )
    with pytest.raises(FrustumError, match="empty"):
        sample_fixed_count(0, 4, rng)


@pytest.mark.parametrize("make_camera", [_pinhole, _panorama])
def test_one_projection_per_frame_gives_each_box_the_per_box_mask_bit_for_bit(make_camera):
    """The fast path (``project_cloud`` once, shared by the frame's boxes) against the obvious
    slow one (project the cloud again for every box), including seam-crossing panorama boxes."""
    from tracking.geometry.frustum import project_cloud

    cam = make_camera()
    rng = np.random.default_rng(7)
    pts = np.concatenate([rng.uniform(-30, 30, (20000, 2)), rng.uniform(-2, 3, (20000, 1))], 1)
    pts = np.concatenate([pts, rng.uniform(0, 1, (20000, 1))], 1)  # + intensity
    w, h = cam.width, cam.height
    x1 = rng.uniform(-0.05 * w, w, 40)
    y1 = rng.uniform(0, 0.8 * h, 40)
    boxes = np.stack([x1, y1, x1 + rng.uniform(5, 0.2 * w, 40), y1 + rng.uniform(5, h, 40)], 1)
    if isinstance(cam, CylindricalCamera):
        boxes[0] = [w - 30.0, 10.0, w + 40.0, h - 10.0]  # across the seam
    projected = project_cloud(cam, pts)
    hits = 0
    for box in boxes:
        slow = frustum_mask(cam, pts[:, :3], box)
        np.testing.assert_array_equal(frustum_mask(cam, pts[:, :3], box, projected), slow)
        hits += int(slow.sum() > 0)
        a = extract_frustum(cam, pts, box, 64, np.random.default_rng(1), 1)
        b = extract_frustum(cam, pts, box, 64, np.random.default_rng(1), 1, projected)
        assert (a is None) == (b is None)
        if a is not None and b is not None:
            np.testing.assert_array_equal(a.points, b.points)
            np.testing.assert_array_equal(a.indices, b.indices)
    assert hits >= 20  # the boxes do see points
    with pytest.raises(ValueError, match="projected cloud has 20000 points, points 10"):
        frustum_mask(cam, pts[:10, :3], boxes[0], projected)
