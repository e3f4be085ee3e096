"""Bags written with ``rosbags`` read back to the same frames; bad bags give clear errors or counted skips."""

from __future__ import annotations

import numpy as np
import pytest

from tracking.geometry.projection import CylindricalCamera
from tracking.geometry.transforms import RigidTransform, rot_z
from tracking.sources.frame import SensorFrame, SourceError
from tracking.sources.images import encode_jpeg
from tracking.sources.rosbag import RosbagSource, write_rosbag

CAM = CylindricalCamera(200, 40, 20.0, 20.0)
L2B = {
    "upper": RigidTransform(rot_z(0.085), np.array([0.0, 0.0, 0.33529])),
    "lower": RigidTransform(np.eye(3), np.array([0.0, 0.0, -0.13511])),
}


def _frames(n: int = 3, seed: int = 0) -> list[SensorFrame]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        img = rng.integers(0, 255, (40, 200, 3), dtype=np.uint8)
        clouds = {
            "upper": rng.normal(size=(50, 4)).astype(np.float32).astype(np.float64),
            "lower": rng.normal(size=(30, 4)).astype(np.float32).astype(np.float64),
        }
        out.append(SensorFrame("s", i, 1000.0 + i / 15.0, img, clouds, encode_jpeg(img)))
    return out


def _bag(tmp_path, version: int, name: str = "b") -> object:
    return tmp_path / (f"{name}.bag" if version == 1 else name)


@pytest.mark.parametrize("version", [1, 2])
@pytest.mark.parametrize("compressed", [True, False])
def test_bag_round_trip_gives_the_same_frames(tmp_path, version, compressed):
    frames = _frames()
    path = _bag(tmp_path, version)
    assert write_rosbag(path, frames, ros_version=version, compressed=compressed) == 3
    got = list(RosbagSource(path, camera=CAM, lidar_to_base=L2B))
    assert [g.frame for g in got] == [0, 1, 2]
    for g, f in zip(got, frames, strict=True):
        assert g.timestamp == pytest.approx(f.timestamp, abs=1e-9)
        for k in ("upper", "lower"):
            np.testing.assert_array_equal(g.clouds[k], f.clouds[k])
        np.testing.assert_allclose(g.points_base(L2B), f.points_base(L2B), atol=0, rtol=0)
        if compressed:  # the source's own JPEG bytes travel: same decode
            from tracking.sources.images import decode_image

            np.testing.assert_array_equal(g.image, decode_image(f.image_bytes, "x"))
        else:
            np.testing.assert_array_equal(g.image, f.image)


def test_missing_topic_names_the_topic_and_lists_what_exists(tmp_path):
    path = _bag(tmp_path, 1)
    write_rosbag(path, _frames(1))
    src = RosbagSource(path, camera=CAM, lidar_to_base=L2B, image_topic="/no/such/topic")
    with pytest.raises(
        SourceError, match=r"'/no/such/topic' not in the bag; it has: .*velodyne_points"
    ):
        list(src)


def test_topic_of_the_wrong_type_is_refused(tmp_path):
    path = _bag(tmp_path, 2)
    write_rosbag(path, _frames(1), ros_version=2)
    src = RosbagSource(
        path, camera=CAM, lidar_to_base=L2B, image_topic="/upper_velodyne/velodyne_points"
    )
    with pytest.raises(SourceError, match="is sensor_msgs/msg/PointCloud2, expected"):
        list(src)


def test_frame_without_point_cloud_is_kept_and_counted(tmp_path):
    frames = _frames(3)
    frames[1].clouds = {"upper": frames[1].clouds["upper"]}  # the lower scan is missing
    path = _bag(tmp_path, 1)
    write_rosbag(path, frames)
    src = RosbagSource(path, camera=CAM, lidar_to_base=L2B, sync_tolerance_s=0.02)
    got = list(src)
    assert len(got) == 3
    assert set(got[1].clouds) == {"upper"}
    assert src.skips.as_dict() == {"no_pointcloud": 1}


def test_undecodable_image_is_a_counted_skip_or_an_error(tmp_path):
    frames = _frames(3)
    frames[2].image_bytes = b"\xff\xd8 not a jpeg"
    path = _bag(tmp_path, 2)
    write_rosbag(path, frames, ros_version=2)
    src = RosbagSource(path, camera=CAM, lidar_to_base=L2B)
    assert [f.frame for f in src] == [0, 1]
    assert src.skips.as_dict() == {"bad_frame": 1}
    strict = RosbagSource(path, camera=CAM, lidar_to_base=L2B, on_bad_frame="raise")
    with pytest.raises(SourceError, match=r"message 2 on .*field 'image'.*do not decode"):
        list(strict)


def test_not_a_bag_and_missing_bag(tmp_path):
    with pytest.raises(SourceError, match="bag not found"):
        RosbagSource(tmp_path / "none.bag", camera=CAM, lidar_to_base=L2B)
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"#ROSBAG V2.0\nrubbish")
    with pytest.raises(SourceError, match="not a readable ROS1/ROS2 bag"):
        list(RosbagSource(junk, camera=CAM, lidar_to_base=L2B))
