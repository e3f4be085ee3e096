"""JRDB readers/writers: PCD (cross-checked against pypcd4), calibration, labels, the real frame."""

from __future__ import annotations

import json
import logging
import struct

import numpy as np
import pytest
import yaml

from tracking.geometry.projection import CylindricalCamera
from tracking.geometry.transforms import RigidTransform, rot_z
from tracking.io.errors import DataFormatError
from tracking.io.jrdb.calibration import (
    LIDARS,
    JRDBCalibration,
    JRDBCameraIntrinsics,
    lidar_to_base_from_lidars_yaml,
    read_jrdb_calibration,
    write_jrdb_calibration,
)
from tracking.io.jrdb.dataset import JRDBDataset, read_image_timestamps, write_image_timestamps
from tracking.io.jrdb.labels import (
    JRDBBoxes2D,
    JRDBBoxes3D,
    read_labels_2d,
    read_labels_3d,
    write_labels_2d,
    write_labels_3d,
)
from tracking.io.jrdb.pcd import read_pcd, write_pcd

SEQ = "bytes-cafe-2019-02-07_0"


def _columns(n=50, seed=0):
    rng = np.random.default_rng(seed)
    return {
        "x": rng.normal(size=n).astype(np.float32),
        "y": rng.normal(size=n).astype(np.float32),
        "z": rng.normal(size=n).astype(np.float32),
        "intensity": rng.uniform(0, 255, n).astype(np.float32),
        "ring": rng.integers(0, 16, n).astype(np.uint16),
        "normal": rng.normal(size=(n, 3)),  # float64, count 3
    }


@pytest.mark.parametrize("encoding", ["ascii", "binary", "binary_compressed"])
def test_pcd_round_trip_every_encoding_and_pypcd4_agrees(tmp_path, encoding):
    from pypcd4 import PointCloud

    cols = _columns()
    write_pcd(tmp_path / "c.pcd", cols, encoding=encoding)
    cloud = read_pcd(tmp_path / "c.pcd")
    assert cloud.fields == tuple(cols) and len(cloud) == 50
    for name, col in cols.items():
        assert cloud.columns[name].dtype == col.dtype
        np.testing.assert_array_equal(cloud.columns[name], col)
    single = {k: v for k, v in cols.items() if k != "normal"}
    write_pcd(tmp_path / "s.pcd", single, encoding=encoding)
    theirs = PointCloud.from_path(tmp_path / "s.pcd").numpy()
    np.testing.assert_array_equal(read_pcd(tmp_path / "s.pcd").stack(list(single)), theirs)


def test_pcd_empty_cloud_round_trips(tmp_path):
    write_pcd(tmp_path / "e.pcd", {k: np.zeros(0, np.float32) for k in "xyz"})
    assert read_pcd(tmp_path / "e.pcd").xyz().shape == (0, 3)


def _corrupt(tmp_path, transform, name="bad.pcd"):
    write_pcd(tmp_path / "ok.pcd", _columns(200))
    blob = (tmp_path / "ok.pcd").read_bytes()
    (tmp_path / name).write_bytes(transform(blob))
    return tmp_path / name


def _body_at(blob: bytes) -> int:
    return blob.index(b"DATA binary_compressed\n") + len(b"DATA binary_compressed\n")


@pytest.mark.parametrize(
    ("transform", "match"),
    [
        (lambda b: b[: len(b) - 40], r"bad\.pcd: field 'DATA': file truncated"),
        (
            lambda b: b[: _body_at(b) + 8] + bytes(len(b) - _body_at(b) - 8),
            r"field 'DATA': LZF data",
        ),
        (
            lambda b: b[: _body_at(b)] + struct.pack("<II", 10, 7) + b[_body_at(b) + 8 :],
            r"field 'DATA': uncompressed size 7 != ",
        ),
        (lambda b: b.replace(b"FIELDS", b"FIELDZ"), r"line 3: field 'FIELDZ': unknown header key"),
        (
            lambda b: b.replace(b"DATA binary_compressed", b"DATA zip"),
            r"field 'DATA': unknown DATA 'zip'",
        ),
        (
            lambda b: b.replace(b"TYPE F F F F U F", b"TYPE F F F F U X"),
            r"field 'normal': unsupported TYPE X",
        ),
        (
            lambda b: b.replace(b"SIZE 4 4 4 4 2 8", b"SIZE 4 4 4 4 2"),
            r"field 'SIZE': 5 entries for 6 FIELDS",
        ),
        (lambda b: b[:20], r"header ends before a DATA line"),
        (
            lambda b: b.replace(b"WIDTH 200", b"WIDTH 100"),
            r"field 'POINTS': WIDTH x HEIGHT = 100 but POINTS = 200",
        ),
    ],
)
def test_corrupt_pcd_names_file_and_field(tmp_path, transform, match):
    with pytest.raises(DataFormatError, match=match):
        read_pcd(_corrupt(tmp_path, transform))


def test_short_binary_pcd_and_missing_field(tmp_path):
    write_pcd(tmp_path / "b.pcd", _columns(10), encoding="binary")
    (tmp_path / "t.pcd").write_bytes((tmp_path / "b.pcd").read_bytes()[:-5])
    with pytest.raises(DataFormatError, match=r"binary data holds \d+ bytes, 10 points need"):
        read_pcd(tmp_path / "t.pcd")
    write_pcd(tmp_path / "xy.pcd", {"x": np.zeros(3), "y": np.zeros(3)})
    with pytest.raises(DataFormatError, match=r"field 'z': missing \(has x y\)"):
        read_pcd(tmp_path / "xy.pcd").xyz()


def _calibration(theta=0.085) -> JRDBCalibration:
    cams = {
        f"sensor_{k}": JRDBCameraIntrinsics(
            np.array([[480.0, 0, 350], [0, 470.0 + k, 200.0 + k], [0, 0, 1]]), np.zeros(5), 752, 480
        )
        for k in range(10)
    }
    rz = rot_z(theta)
    lidars = {
        "upper_velodyne": RigidTransform(rz, -rz @ np.array([0.0, 0.0, -0.33529])),
        "lower_velodyne": RigidTransform(np.eye(3), np.array([0.0, 0.0, -0.13511])),
    }
    return JRDBCalibration(lidars, CylindricalCamera(3760, 480, 474.0, 204.0), cams)


def test_calibration_round_trip_and_lower_median(tmp_path):
    write_jrdb_calibration(tmp_path, _calibration())
    back = read_jrdb_calibration(tmp_path)
    # fy over sensors 0, 2, 4, 6, 8 = 470, 472, ..., 478 -> median 474; cy likewise 204
    assert (back.stitched.focal_v, back.stitched.v0, back.stitched.width) == (474.0, 204.0, 3760)
    for lidar in LIDARS:
        np.testing.assert_allclose(
            back.lidar_to_base(lidar).matrix(),
            _calibration().lidars[lidar].matrix(),
            atol=1e-12,
        )
    # the upper lidar sits 0.33529 m above the base origin
    np.testing.assert_allclose(back.lidar_to_base("upper").apply([[0.0, 0, 0]]), [[0, 0, 0.33529]])
    odd = read_jrdb_calibration(tmp_path, stitched_sensors=("sensor_1", "sensor_2"))
    assert odd.stitched.focal_v == 471.0  # the lower of two middle values, as torch.median


def _edit_yaml(path, edit):
    tree = yaml.safe_load(path.read_text())
    edit(tree)
    path.write_text(yaml.safe_dump(tree))


@pytest.mark.parametrize(
    ("file", "edit", "match"),
    [
        (
            "defaults.yaml",
            lambda t: t["calibrated"].pop("lidar_lower_to_rgb"),
            r"field 'calibrated.lidar_lower_to_rgb': missing",
        ),
        (
            "defaults.yaml",
            lambda t: t["calibrated"]["lidar_upper_to_rgb"].update(rotation=[0.1, 0, 0]),
            r"only a rotation about z",
        ),
        (
            "defaults.yaml",
            lambda t: t["calibrated"]["lidar_upper_to_rgb"].update(translation=[0, 0]),
            r"translation': expected 3 numbers, got 2",
        ),
        (
            "defaults.yaml",
            lambda t: t["image"].update(stitched_image_offset=1000),
            r"stitched_image_offset",
        ),
        (
            "cameras.yaml",
            lambda t: t["cameras"]["sensor_4"].update(K="1 2 3"),
            r"field 'cameras.sensor_4.K': expected 9 numbers, got 3",
        ),
        (
            "cameras.yaml",
            lambda t: t["cameras"].pop("sensor_6"),
            r"field 'cameras.sensor_6': camera needed for the stitched",
        ),
    ],
)
def test_bad_calibration_names_file_and_key(tmp_path, file, edit, match):
    write_jrdb_calibration(tmp_path, _calibration())
    _edit_yaml(tmp_path / file, edit)
    with pytest.raises(DataFormatError, match=match):
        read_jrdb_calibration(tmp_path)


def test_calibration_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"cameras\.yaml not found"):
        read_jrdb_calibration(tmp_path)


LABELS_3D = {
    "labels": {
        "000001.pcd": [
            {
                "label_id": "pedestrian:12",
                "box": {
                    "cx": 1.5,
                    "cy": -2.0,
                    "cz": 0.1,
                    "l": 0.6,
                    "w": 0.5,
                    "h": 1.7,
                    "rot_z": 4.0,
                },
                "attributes": {"num_points": 220, "distance": 2.5},
                "observation_angle": 0.3,
            }
        ],
        "000000.pcd": [],
    }
}
LABELS_2D = {
    "labels": {
        "000000.jpg": [
            {
                "label_id": "pedestrian:12",
                "box": [3700.0, 100.0, 90.0, 200.0],
                "attributes": {"occlusion": "Severely_occluded", "truncated": "true"},
            },
            {"label_id": "pedestrian:3", "box": [10, 20, 30, 40], "attributes": {}},
        ]
    }
}


def test_labels_exact_values_and_round_trip(tmp_path):
    (tmp_path / "l3.json").write_text(json.dumps(LABELS_3D))
    l3 = read_labels_3d(tmp_path / "l3.json")
    assert list(l3) == [0, 1] and len(l3[0]) == 0 and l3[0].boxes.shape == (0, 7)
    np.testing.assert_allclose(l3[1].boxes, [[1.5, -2.0, 0.1, 0.6, 0.5, 1.7, 4.0 - 2 * np.pi]])
    assert l3[1].track_id.tolist() == [12] and l3[1].num_points.tolist() == [220]
    write_labels_3d(tmp_path / "out" / "l3.json", l3)
    again = read_labels_3d(tmp_path / "out" / "l3.json")
    np.testing.assert_array_equal(again[1].boxes, l3[1].boxes)
    assert again[1].observation_angle.tolist() == [0.3]

    (tmp_path / "l2.json").write_text(json.dumps(LABELS_2D))
    l2 = read_labels_2d(tmp_path / "l2.json")[0]
    # a box across the panorama seam keeps x2 > 3760
    np.testing.assert_array_equal(l2.boxes, [[3700, 100, 3790, 300], [10, 20, 40, 60]])
    assert l2.occlusion.tolist() == [2, -1] and l2.truncated.tolist() == [True, False]
    write_labels_2d(tmp_path / "l2b.json", {0: l2})
    back = read_labels_2d(tmp_path / "l2b.json")[0]
    np.testing.assert_array_equal(back.boxes, l2.boxes)
    assert back.occlusion.tolist() == [2, -1] and back.label_id.tolist() == [
        "pedestrian:12",
        "pedestrian:3",
    ]
    assert isinstance(back, JRDBBoxes2D) and isinstance(again[1], JRDBBoxes3D)


def _bad3d(mutate):
    tree = json.loads(json.dumps(LABELS_3D))
    mutate(tree["labels"]["000001.pcd"][0])
    return tree


@pytest.mark.parametrize(
    ("tree", "match"),
    [
        (
            _bad3d(lambda o: o["box"].pop("rot_z")),
            r"l\.json:frame 1: field 'box.rot_z': object 0: missing",
        ),
        (
            _bad3d(lambda o: o["box"].update(w=float("nan"))),
            r"frame 1: field 'box.w': object 0: expected a finite number, got nan",
        ),
        (_bad3d(lambda o: o["box"].update(h=0)), r"field 'box.h': object 0: size must be > 0"),
        (
            _bad3d(lambda o: o["box"].update(cx="1")),
            r"field 'box.cx': object 0: expected a finite number, got '1'",
        ),
        (
            _bad3d(lambda o: o.update(label_id="pedestrian")),
            r"field 'label_id': object 0: label_id 'pedestrian' is not",
        ),
        (_bad3d(lambda o: o.pop("box")), r"field 'box': object 0: no 'box' object"),
        ({"labels": {"first.pcd": []}}, r"field 'labels': frame key 'first.pcd' is not"),
        ({"frames": {}}, r"expected an object with a 'labels' object"),
    ],
)
def test_bad_3d_labels_name_frame_and_field(tmp_path, tree, match):
    (tmp_path / "l.json").write_text(json.dumps(tree))
    with pytest.raises(DataFormatError, match=match):
        read_labels_3d(tmp_path / "l.json")


def test_bad_2d_labels_and_bad_json(tmp_path):
    tree = json.loads(json.dumps(LABELS_2D))
    tree["labels"]["000000.jpg"][1]["attributes"]["occlusion"] = "Hidden"
    (tmp_path / "l.json").write_text(json.dumps(tree))
    with pytest.raises(
        DataFormatError,
        match=r"frame 0: field 'attributes.occlusion': object 1: unknown occlusion 'Hidden'",
    ):
        read_labels_2d(tmp_path / "l.json")
    tree["labels"]["000000.jpg"][1]["box"] = [1, 2, 3]
    (tmp_path / "l.json").write_text(json.dumps(tree))
    with pytest.raises(
        DataFormatError, match=r"field 'box': object 1: expected box \[x, y, w, h\]"
    ):
        read_labels_2d(tmp_path / "l.json")
    (tmp_path / "j.json").write_text('{"labels": {')
    with pytest.raises(DataFormatError, match=r"j\.json: not valid JSON"):
        read_labels_2d(tmp_path / "j.json")


def test_frame_points_merge_both_lidars_and_drop_nan_with_a_count(tmp_path, caplog):
    data = JRDBDataset(tmp_path)
    calib = _calibration(theta=np.pi / 2)
    f32 = np.float32
    up = {
        "x": np.array([1.0, np.nan], f32),
        "y": np.zeros(2, f32),
        "z": np.zeros(2, f32),
        "intensity": np.array([5.0, 6.0], f32),
    }
    low = {
        "x": np.array([2.0], f32),
        "y": np.zeros(1, f32),
        "z": np.zeros(1, f32),
        "intensity": np.array([7.0], f32),
    }
    write_pcd(data.pointcloud_path("upper", "s", 3), up)
    write_pcd(data.pointcloud_path("lower_velodyne", "s", 3), low)
    seq = data.sequence("s")
    assert data.sequences() == ["s"] and seq.frame_ids == [3]
    assert seq.pointcloud(3, "lower").points.tolist() == [[2.0, 0.0, 0.0]]
    with caplog.at_level(logging.WARNING):
        pts = seq.frame_points(3, calib)
    assert "dropped 1 of 2 points" in caplog.text
    # upper: rotated 90 deg about z and lifted 0.33529; lower: lowered 0.13511
    np.testing.assert_allclose(pts, [[0, 1, 0.33529, 5, 0], [2, 0, -0.13511, 7, 1]], atol=1e-7)
    with pytest.raises(ValueError, match=r"lidar must be one of"):
        seq.pointcloud(3, "middle")


def test_sequence_frames_come_from_stitched_images_and_timestamps(tmp_path):
    data = JRDBDataset(tmp_path)
    for f in (0, 1, 2):
        data.image_path("s", f).parent.mkdir(parents=True, exist_ok=True)
        data.image_path("s", f).write_bytes(b"")
    seq = data.sequence("s")
    assert seq.frame_ids == [0, 1, 2] and seq.timestamp(1) is None
    stamps = {
        "data": [
            {"cameras": [{"name": "image_0", "url": "image_0/s/000000.jpg", "timestamp": 9.0},
                         {"name": "stitched_image0", "url": "image_stitched/s/000000.jpg", "timestamp": 100.5}]},
            {"cameras": [{"name": "stitched_image0", "url": "image_stitched/s/000002.jpg", "timestamp": 100.7}]},
        ]
    }  # fmt: skip
    data.timestamps_path("s").parent.mkdir(parents=True)
    data.timestamps_path("s").write_text(json.dumps(stamps))
    seq = data.sequence("s")
    assert (seq.timestamp(0), seq.timestamp(2)) == (100.5, 100.7)
    write_image_timestamps(tmp_path / "w.json", "s", {3: 1.5, 1: 1.25})
    assert read_image_timestamps(tmp_path / "w.json") == {1: 1.25, 3: 1.5}
    # entries without a stitched camera are numbered by position
    data.timestamps_path("s").write_text(
        json.dumps({"data": [{"timestamp": 5.0}, {"timestamp": 5.25}]})
    )
    assert read_image_timestamps(data.timestamps_path("s")) == {0: 5.0, 1: 5.25}
    data.timestamps_path("s").write_text(
        json.dumps({"data": [{"timestamp": 5.0}] + stamps["data"]})
    )
    with pytest.raises(DataFormatError, match=r"frame 0: field 'url': entry 1: frame listed twice"):
        read_image_timestamps(data.timestamps_path("s"))
    stamps["data"][1]["cameras"][0]["timestamp"] = "soon"
    data.timestamps_path("s").write_text(json.dumps(stamps))
    with pytest.raises(
        DataFormatError, match=r"frames_img\.json:frame 2: field 'timestamp': entry 1"
    ):
        read_image_timestamps(data.timestamps_path("s"))
    with pytest.raises(FileNotFoundError, match=r"JRDB sequence 'nope' not found"):
        data.sequence("nope")


def test_calibration_from_lidars_yaml_alone(tmp_path):
    write_jrdb_calibration(tmp_path, _calibration())
    (tmp_path / "defaults.yaml").unlink()
    calib = JRDBCalibration.from_dir(tmp_path)
    assert (calib.stitched_camera().width, calib.stitched_camera().height) == (3760, 480)
    np.testing.assert_allclose(
        calib.lidar_to_base("upper").matrix(),
        _calibration().lidars["upper_velodyne"].matrix(),
        atol=1e-12,
    )
    (tmp_path / "lidars.yaml").unlink()
    with pytest.raises(FileNotFoundError, match=r"neither defaults\.yaml nor lidars\.yaml"):
        read_jrdb_calibration(tmp_path)


@pytest.mark.data
def test_real_pcd_matches_pypcd4(shared_data):
    from pypcd4 import PointCloud

    data = JRDBDataset(shared_data / "jrdb/sample_frame")
    for lidar, n in (("upper_velodyne", 18417), ("lower_velodyne", 17297)):
        path = data.pointcloud_path(lidar, SEQ, 0)
        cloud = read_pcd(path)
        assert cloud.fields == ("x", "y", "z", "intensity", "ring") and len(cloud) == n
        assert cloud.columns["ring"].dtype == np.uint16
        np.testing.assert_array_equal(cloud.stack(cloud.fields), PointCloud.from_path(path).numpy())


@pytest.mark.data
def test_real_calibration_gives_the_toolkit_projection(shared_data):
    root = shared_data / "jrdb/sample_frame/calibration"
    calib = read_jrdb_calibration(root)
    cam = calib.stitched
    assert (cam.width, cam.height, cam.focal_v, cam.v0) == (3760, 480, 482.924, 209.383)
    from_matrices = lidar_to_base_from_lidars_yaml(
        yaml.safe_load((root / "lidars.yaml").read_text()), root
    )
    for lidar in LIDARS:
        np.testing.assert_allclose(
            from_matrices[lidar].matrix(), calib.lidars[lidar].matrix(), atol=1e-12
        )


@pytest.mark.data
def test_real_lidar_points_land_on_the_person_in_the_panorama(shared_data):
    """The man at columns ~2480-2650 of the stitched image (read off the image by eye) stands
    ~2 m from the robot: LiDAR points projected into his torso must be near, and points in the
    background strips beside him far."""
    data = JRDBDataset(shared_data / "jrdb/sample_frame")
    assert data.sequences() == [SEQ] and data.sequence(SEQ).frame_ids == [0]
    calib = data.calibration()
    pts = data.sequence(SEQ).frame_points(0, calib)
    assert pts.shape == (18417 + 17297, 5)
    uv, ok = calib.stitched.project(pts[:, :3])
    ground_range = np.hypot(pts[:, 0], pts[:, 1])

    def near_fraction(u1, u2, v1, v2):
        m = ok & (uv[:, 0] >= u1) & (uv[:, 0] <= u2) & (uv[:, 1] >= v1) & (uv[:, 1] <= v2)
        assert m.sum() > 50
        return (ground_range[m] < 2.5).mean()

    assert near_fraction(2495, 2585, 100, 350) > 0.9  # torso
    assert near_fraction(2660, 2700, 100, 300) < 0.05  # wall right of him
    assert near_fraction(2440, 2475, 60, 160) < 0.05  # wall left of his head


def test_jrdb_kitti_like_columns_follow_the_toolkit_and_invert():
    from tracking.io.jrdb.kitti_like import boxes_to_jrdb_kitti_like, jrdb_kitti_like_to_boxes

    box = np.array([[3.0, -1.0, 0.2, 0.6, 0.5, 1.8, 0.4]])
    k = boxes_to_jrdb_kitti_like(box)
    # toolkit: x = -cy, y = -cz + h/2, z = cx, rotation_y = -rot_z
    np.testing.assert_allclose(k, [[1.8, 0.5, 0.6, 1.0, -0.2 + 0.9, 3.0, -0.4]], atol=1e-12)
    np.testing.assert_allclose(jrdb_kitti_like_to_boxes(k), box, atol=1e-12)


def test_splits_reader_reads_and_names_file_line_and_split(tmp_path) -> None:
    import pytest

    from tracking.io.errors import DataFormatError
    from tracking.io.jrdb.splits import read_split, read_splits

    path = tmp_path / "splits.json"
    with pytest.raises(FileNotFoundError, match=r"splits\.json: missing"):
        read_splits(tmp_path)
    path.write_text('{"train": ["b", "a"], "val": [], "test": ["c"]}')
    assert read_splits(tmp_path) == {"train": ["b", "a"], "val": [], "test": ["c"]}
    assert read_split(tmp_path, "train") == ["b", "a"]
    with pytest.raises(DataFormatError, match=r"field 'extra': no such split \(has \['test'"):
        read_split(tmp_path, "extra")
    path.write_text('{"train": "a"}')
    with pytest.raises(DataFormatError, match=r"splits\.json: field 'train': must be a list"):
        read_splits(tmp_path)
    path.write_text('{"train": ["a", 3]}')
    with pytest.raises(DataFormatError, match="field 'train'"):
        read_splits(tmp_path)
    path.write_text('{\n"train": [,]}')
    with pytest.raises(DataFormatError, match=r"splits\.json:line 2: not JSON") as err:
        read_splits(tmp_path)
    assert err.value.path == str(path) and err.value.line == 2
    path.write_text('["a"]')
    with pytest.raises(DataFormatError, match="expected an object"):
        read_splits(tmp_path)
