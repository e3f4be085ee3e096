"""The generated rig against hand-checkable values and against the real JRDB calibration."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from datamodules.sample.config import SampleSetConfig
from datamodules.sample.generate import calibration_for
from datamodules.sample.raycast import _slab_z, horizontal_intervals
from datamodules.sample.rig import JRDB_LIDARS, lidar_fan, stitched_camera
from datamodules.sample.scene import KIND_BOX, KIND_ELLIPSE, Primitives
from tracking.io.jrdb import JRDBCalibration


def _two_solids() -> Primitives:
    n = 2
    return Primitives(
        kind=np.array([KIND_ELLIPSE, KIND_BOX]), centre=np.array([[3.0, 0.0], [0.0, 5.0]]),
        z0=np.zeros(n), z1=np.ones(n), half=np.array([[1.0, 1.0], [0.5, 2.0]]),
        yaw=np.array([0.0, np.pi / 2]), owner=np.zeros(n, np.int64), part=np.zeros(n, np.int64),
        colour=np.zeros((n, 3)), colour2=np.zeros((n, 3)), pattern=np.zeros(n, np.int64),
        freq=np.zeros(n), reflect=np.zeros(n),
    )  # fmt: skip


def test_pinned_intervals():
    # a unit circle 3 m ahead: in at 2, out at 4; a 1 x 4 box turned 90 deg, 5 m to the left:
    # its 4 m side runs along x, so the ray up +y meets it from 4.5 to 5.5
    t_in, t_out = horizontal_intervals(
        _two_solids(), np.zeros(2), np.array([0.0, np.pi / 2, np.pi])
    )
    np.testing.assert_allclose(t_in, [[2.0, np.inf], [np.inf, 4.5], [np.inf, np.inf]])
    np.testing.assert_allclose(t_out, [[4.0, np.inf], [np.inf, 5.5], [np.inf, np.inf]])
    lo, hi = _slab_z(np.array([0.0]), np.array([1.0]), 0.5, np.array([-0.25, 0.0, 0.5]))
    np.testing.assert_allclose(lo, [-2.0, -np.inf, -1.0])
    np.testing.assert_allclose(hi, [2.0, np.inf, 1.0])


def test_pinned_lidar_and_camera():
    az, elev = lidar_fan(SampleSetConfig())
    assert len(az) == 360 and az[0] == -np.pi
    np.testing.assert_allclose(np.degrees(elev), np.arange(-15.0, 16.0, 2.0))  # ring 0 lowest
    cam = stitched_camera(SampleSetConfig())
    assert (cam.width, cam.height) == (1128, 144)
    assert cam.focal_v == pytest.approx(144.8772) and cam.v0 == pytest.approx(62.8149)
    upper = dict((m.name, m) for m in JRDB_LIDARS)["upper"].to_base()
    # p_base = Rz(0.085) (p - (0, 0, -0.33529)): the sensor origin sits 0.33529 m above the base
    np.testing.assert_allclose(upper.apply(np.zeros((1, 3)))[0], [0.0, 0.0, 0.33529])


@pytest.mark.data
def test_full_resolution_rig_matches_the_real_jrdb_calibration(shared_data, tmp_path):
    real_dir = shared_data / "jrdb" / "sample_frame" / "calibration"
    real = JRDBCalibration.from_dir(real_dir)
    ours = calibration_for(SampleSetConfig(width=3760))
    assert ours.stitched.width == real.stitched.width == 3760
    assert ours.stitched.height == real.stitched.height == 480
    assert ours.stitched.focal_v == pytest.approx(real.stitched.focal_v)
    assert ours.stitched.v0 == pytest.approx(real.stitched.v0)
    for name in ("upper", "lower"):
        np.testing.assert_allclose(
            ours.lidar_to_base(name).matrix(), real.lidar_to_base(name).matrix(), atol=1e-12
        )
    from tracking.io.jrdb import write_jrdb_calibration

    write_jrdb_calibration(tmp_path, ours)
    written = yaml.safe_load((tmp_path / "lidars.yaml").read_text())
    real_yaml = yaml.safe_load((real_dir / "lidars.yaml").read_text())
    for name in ("upper", "lower"):
        np.testing.assert_allclose(
            written[name]["lidar2ego"], real_yaml[name]["lidar2ego"], atol=1e-12
        )


@pytest.mark.data
def test_base_height_is_where_the_real_floor_is(shared_data):
    """The default base_height (0.95 m) is the floor height seen in the real JRDB sample scans."""
    from tracking.io.jrdb import JRDBDataset

    root = shared_data / "jrdb" / "sample_frame"
    ds = JRDBDataset(root)
    calib = JRDBCalibration.from_dir(root / "calibration")
    pts = ds.sequence(ds.sequences()[0]).frame_points(0, calib)
    z = pts[:, 2]
    hist, edges = np.histogram(z[z < -0.6], bins=np.arange(-1.4, -0.6, 0.025))
    floor = edges[hist.argmax()] + 0.0125
    assert floor == pytest.approx(-SampleSetConfig().base_height, abs=0.05)
