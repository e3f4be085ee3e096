"""JRDB single cameras: the distorted pinhole model (against OpenCV and finite differences), the
ego2cam extrinsics of lidars.yaml, and the real sample frame (against the stitched panorama)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from tracking.geometry.projection import CylindricalCamera, DistortedPinholeCamera
from tracking.geometry.transforms import RigidTransform, rot_z
from tracking.io.errors import DataFormatError
from tracking.io.jrdb import LIDARS, JRDBDataset, read_jrdb_calibration, write_jrdb_calibration
from tracking.io.jrdb.calibration import JRDBCalibration, JRDBCameraIntrinsics

# sensor_0 of the real cameras.yaml
K0 = np.array([[476.71, 0.0, 350.738], [0.0, 479.505, 209.532], [0.0, 0.0, 1.0]])
D0 = np.array([-0.336591, 0.159742, 0.00012697, -7.22557e-05, -0.0461953])
# camera axes from the base frame (x forward, y left, z up): x_cam = -y, y_cam = -z, z_cam = x
BASE_TO_CAM = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])


def test_distorted_pinhole_exact_values():
    cam = DistortedPinholeCamera(
        np.array([[500.0, 0, 300], [0, 400.0, 200], [0, 0, 1]]),
        np.array([0.1, 0, 0.01, 0, 0]),
        640,
        480,
    )
    # x = 0.5, y = 0.25: radial 1.03125, tangential (+0.0025, +0.004375)
    uv, ok = cam.project([[1.0, 0.5, 2.0], [0.0, 0.0, 3.0], [0.0, 0.0, -1.0]])
    np.testing.assert_allclose(uv[:2], [[559.0625, 304.875], [300.0, 200.0]], atol=1e-12)
    assert ok.tolist() == [True, True, False]


def test_distorted_pinhole_matches_opencv_and_its_jacobian_finite_differences():
    import cv2

    rng = np.random.default_rng(3)
    rotation = cv2.Rodrigues(rng.normal(size=3) * 0.2)[0] @ BASE_TO_CAM
    to_cam = RigidTransform(rotation, rng.normal(size=3) * 0.1)
    cam = DistortedPinholeCamera(K0, D0, 752, 480, to_cam)
    pts = np.column_stack(
        [rng.uniform(1, 8, 200), rng.uniform(-4, 4, 200), rng.uniform(-1, 1, 200)]
    )
    uv, ok = cam.project(pts)
    assert ok.sum() > 100
    ref, _ = cv2.projectPoints(pts, cv2.Rodrigues(rotation)[0], to_cam.translation, K0, D0)
    np.testing.assert_allclose(uv[ok], ref[ok, 0], atol=1e-9)
    eps = 1e-6
    numeric = np.stack(
        [
            (cam.project(pts + eps * e)[0] - cam.project(pts - eps * e)[0]) / (2 * eps)
            for e in np.eye(3)
        ],
        axis=2,
    )
    np.testing.assert_allclose(cam.jacobian(pts)[ok], numeric[ok], rtol=1e-5, atol=1e-4)


def test_points_past_the_distortion_fold_are_invalid_though_they_land_in_the_image():
    cam = DistortedPinholeCamera(K0, D0, 752, 480)
    # d/dr [r (1 + k1 r^2 + k2 r^4 + k3 r^6)] = 1 + 3 k1 s + 5 k2 s^2 + 7 k3 s^3 (s = r^2) first
    # reaches 0 at s = 1.70269 for sensor_0 (52.5 deg off-axis)
    assert cam.fold_radius2 == pytest.approx(1.70269, abs=1e-5)
    r = np.sqrt(2.5)  # 58 deg off-axis: folded back to a distorted radius of ~0.69
    uv, ok = cam.project([[r, 0.0, 1.0], [0.8, 0.0, 1.0]])
    assert 0 <= uv[0, 0] < 752 and 0 <= uv[0, 1] < 480
    assert ok.tolist() == [False, True]
    no_fold = DistortedPinholeCamera(K0, np.zeros(5), 752, 480)
    assert no_fold.fold_radius2 == np.inf


def test_undistort_inverts_project_and_marks_unreachable_corners():
    cam = DistortedPinholeCamera(K0, D0, 752, 480)
    u, v = np.meshgrid(np.linspace(0, 751, 41), np.linspace(0, 479, 31))
    uv = np.column_stack([u.ravel(), v.ravel()])
    xy = cam.undistort(uv)
    reachable = np.isfinite(xy).all(axis=1)
    # the far corners lie past the largest radius r (1 + k1 r^2 + k2 r^4 + k3 r^6) reaches (0.865)
    assert 0.95 < reachable.mean() < 0.97 and not reachable[40] and reachable[len(uv) // 2]
    back, ok = cam.project(np.column_stack([xy[reachable], np.ones(reachable.sum())]))
    assert ok.all()
    np.testing.assert_allclose(back, uv[reachable], atol=1e-8)


def test_rays_and_frustum_angle_of_a_distorted_camera():
    from tracking.geometry.frustum import FrustumError, frustum_angle, frustum_mask

    rotation = BASE_TO_CAM @ rot_z(np.radians(72.0))  # looks 72 deg to the right
    to_cam = RigidTransform(rotation, np.array([0.0, 0.08, -0.057]))
    cam = DistortedPinholeCamera(K0, D0, 752, 480, to_cam)
    centre = to_cam.inverse().apply([[0.0, 0.0, 0.0]])[0]
    point = np.array([2.0, -4.0, 0.3])  # base frame, in view
    uv, ok = cam.project([point])
    assert ok[0]
    direction = (point - centre) / np.linalg.norm(point - centre)
    np.testing.assert_allclose(cam.rays(uv)[0], direction, atol=1e-9)
    box = np.array([uv[0, 0] - 10, uv[0, 1] - 10, uv[0, 0] + 10, uv[0, 1] + 10])
    assert frustum_angle(cam, box) == pytest.approx(np.arctan2(direction[1], direction[0]))
    assert frustum_mask(cam, np.array([point, -point]), box).tolist() == [True, False]
    with pytest.raises(FrustumError, match="outside the camera's distortion model"):
        frustum_angle(cam, np.array([740.0, 0.0, 751.0, 4.0]))


def _calibration_with_cameras() -> JRDBCalibration:
    cams = {f"sensor_{k}": JRDBCameraIntrinsics(K0, D0, 752, 480) for k in range(10)}
    lidars = {
        "upper_velodyne": RigidTransform(np.eye(3), np.array([0.0, 0.0, 0.33529])),
        "lower_velodyne": RigidTransform(np.eye(3), np.array([0.0, 0.0, -0.13511])),
    }
    fits = {
        lidar: {
            # camera j looks 72 j degrees to the right: turn that direction onto +x, then axes
            f"sensor_{k}": RigidTransform(
                BASE_TO_CAM @ rot_z(np.radians(72.0 * j)), np.array([0.0, dz, -0.057])
            )
            for j, k in enumerate((0, 2, 4, 6, 8))
        }
        for lidar, dz in zip(LIDARS, (0.08, 0.03), strict=True)
    }
    return JRDBCalibration(lidars, CylindricalCamera(3760, 480, 479.505, 209.532), cams, "", fits)


def test_camera_extrinsics_round_trip_and_camera_takes_base_points(tmp_path):
    write_jrdb_calibration(tmp_path, _calibration_with_cameras())
    back = read_jrdb_calibration(tmp_path)
    for lidar in LIDARS:
        assert sorted(back.camera_extrinsics[lidar]) == [f"sensor_{k}" for k in (0, 2, 4, 6, 8)]
    cam = back.camera(0)
    assert cam.width == 752 and np.array_equal(cam.K, K0) and np.array_equal(cam.D, D0)
    # 5 m straight ahead, 0.08 m below camera 0's centre for the upper fit -> centre column
    uv, ok = cam.project([[5.0, 0.0, 0.0]])
    assert ok[0] and abs(uv[0, 0] - 350.738) < 1e-4 and uv[0, 1] > 209.532  # p2 term: 9e-6 px
    assert back.camera("sensor_2", "lower").to_camera.translation[1] == pytest.approx(0.03)
    # camera 2 looks 72 deg to the right (clockwise from above): a point there hits its centre
    ahead_2 = [[5 * np.cos(np.radians(-72)), 5 * np.sin(np.radians(-72)), 0.0]]
    assert back.camera(2).project(ahead_2)[0][0, 0] == pytest.approx(350.738)
    toolkit = back.camera(0, distortion="jrdb_toolkit")
    assert toolkit.D.tolist() == [D0[0], D0[1], 0.0, 0.0, D0[2]]
    with pytest.raises(ValueError, match="distortion must be"):
        back.camera(0, distortion="fisheye")
    with pytest.raises(KeyError, match=r"no camera 'sensor_11'"):
        back.camera(11)
    with pytest.raises(KeyError, match=r"no upper\.sensor_1\.ego2cam in lidars\.yaml"):
        back.camera(1)


def test_bad_ego2cam_names_file_and_field(tmp_path):
    write_jrdb_calibration(tmp_path, _calibration_with_cameras())
    path = tmp_path / "lidars.yaml"
    tree = yaml.safe_load(path.read_text())
    tree["lower"]["sensor_4"]["ego2cam"][0][0] = 2.0
    path.write_text(yaml.safe_dump(tree))
    with pytest.raises(
        DataFormatError, match=r"lidars\.yaml: field 'lower\.sensor_4\.ego2cam': not a rigid"
    ):
        read_jrdb_calibration(tmp_path)
    del tree["lower"]["sensor_4"]["ego2cam"]
    tree["lower"]["sensor_4"]["K"] = [1, 2]
    path.write_text(yaml.safe_dump(tree))
    with pytest.raises(
        DataFormatError, match=r"field 'lower\.sensor_4\.ego2cam': missing calibration key"
    ):
        read_jrdb_calibration(tmp_path)


def _gray(path, sigma=5.0):
    import cv2

    from tracking.io.images import read_image_rgb

    gray = cv2.cvtColor(read_image_rgb(path), cv2.COLOR_RGB2GRAY).astype(np.float64)
    return cv2.GaussianBlur(gray, (0, 0), sigma)


def _sample(image, uv):
    px = np.round(uv).astype(np.int64)
    return image[np.clip(px[:, 1], 0, image.shape[0] - 1), np.clip(px[:, 0], 0, image.shape[1] - 1)]


@pytest.mark.data
def test_real_cameras_see_what_the_panorama_sees_at_the_same_lidar_points(shared_data):
    """Each LiDAR point that lands in camera k must show the same brightness there as where it
    lands in the stitched panorama (built from these cameras). Measured correlations: 0.83-0.94;
    the same points mirrored left-right score <= 0.33, shifted 40 px right <= 0.68."""
    data = JRDBDataset(shared_data / "jrdb/sample_frame")
    seq = data.sequence(data.sequences()[0])
    calib = data.calibration()
    pts = seq.frame_points(0, calib)
    uv_pano, ok_pano = calib.stitched.project(pts[:, :3])
    pano = _gray(seq.image_path(0))
    for k in (0, 2, 4, 6, 8):
        image = _gray(seq.image_path(0, str(k)))
        uv, ok = np.zeros((len(pts), 2)), np.zeros(len(pts), bool)
        for index, lidar in enumerate(LIDARS):
            mine = pts[:, 4] == index
            uv[mine], ok[mine] = calib.camera(k, lidar).project(pts[mine, :3])
        inside = (
            ok & ok_pano & (uv[:, 0] >= 0) & (uv[:, 0] <= 751) & (uv[:, 1] >= 0) & (uv[:, 1] <= 479)
        )
        assert inside.sum() > 8000, k  # a fifth of the 35714 points, each camera a fifth of 360
        target = _sample(pano, uv_pano[inside])

        def corr(uv_k, image=image, target=target):
            return np.corrcoef(_sample(image, uv_k), target)[0, 1]

        right = corr(uv[inside])
        assert right > 0.8, (k, right)
        assert corr(np.column_stack([751 - uv[inside, 0], uv[inside, 1]])) < right - 0.45, k
        assert corr(uv[inside] + [40.0, 0.0]) < right - 0.15, k


@pytest.mark.data
def test_real_camera_axes_follow_the_panorama_order(shared_data):
    """The stitched image runs clockwise from above: image_6, 8, 0, 2, 4 from left to right, with
    camera 0 looking straight ahead (panorama column 1880)."""
    calib = read_jrdb_calibration(shared_data / "jrdb/sample_frame/calibration")
    columns = {}
    for k in (0, 2, 4, 6, 8):
        centre_ray = calib.camera(k).to_camera.inverse().apply([[0.0, 0.0, 5.0]])
        columns[k] = calib.stitched.project(centre_ray)[0][0, 0]
    assert sorted(columns, key=columns.get) == [6, 8, 0, 2, 4]
    assert abs(columns[0] - 1880) < 5
    gaps = np.diff(sorted(columns.values()))
    assert np.all(np.abs(gaps - 3760 / 5) < 60)  # about 72 deg apart
