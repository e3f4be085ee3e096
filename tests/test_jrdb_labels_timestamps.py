"""JRDB per-camera and stitched 2D labels, 2D-3D correspondences by label id, point-cloud
timestamps (frames_pc.json)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tracking.io.errors import DataFormatError
from tracking.io.jrdb import (
    JRDBBoxes2D,
    JRDBBoxes3D,
    JRDBDataset,
    correspond_2d_3d,
    read_image_timestamps,
    read_pointcloud_timestamps,
    write_labels_2d,
    write_labels_3d,
    write_pointcloud_timestamps,
)


def _boxes_2d(ids, x0=10.0):
    n = len(ids)
    boxes = np.column_stack(
        [x0 + np.arange(n), np.full(n, 5.0), x0 + 20 + np.arange(n), np.full(n, 60.0)]
    )
    return JRDBBoxes2D(
        np.array(ids, np.str_).reshape(-1), np.array([int(i.split(":")[1]) for i in ids], np.int64),
        boxes.reshape(-1, 4), np.zeros(n, np.int64), np.zeros(n, bool),
    )  # fmt: skip


def _boxes_3d(ids):
    n = len(ids)
    boxes = np.column_stack(
        [np.arange(n) + 1.0, np.zeros((n, 2)), np.full((n, 3), 0.6), np.zeros(n)]
    )
    return JRDBBoxes3D(
        np.array(ids, np.str_).reshape(-1), np.array([int(i.split(":")[1]) for i in ids], np.int64),
        boxes.reshape(-1, 7), np.full(n, 100, np.int64), np.full(n, np.nan),
    )  # fmt: skip


def _layout(tmp_path):
    data = JRDBDataset(tmp_path)
    image = data.image_path("s", 0)
    image.parent.mkdir(parents=True)
    image.write_bytes(b"")
    return data


def test_camera_and_stitched_2d_label_files_have_their_jrdb_names(tmp_path):
    data = _layout(tmp_path)
    assert data.labels_2d_camera_path("s", 4) == tmp_path / "labels/labels_2d/s_image4.json"
    assert data.labels_2d_stitched_path("s") == tmp_path / "labels/labels_2d_stitched/s.json"
    assert data.labels_2d_path("s") == data.labels_2d_stitched_path("s")  # the older name
    # a single-camera file as JRDB writes it
    raw = {
        "labels": {
            "000000.jpg": [
                {
                    "label_id": "pedestrian:5", "box": [100, 120.5, 30, 80], "file_id": "000000.jpg",
                    "attributes": {"occlusion": "Severely_occluded", "truncated": "true", "area": 2400},
                }
            ],
            "000001.jpg": [],
        }
    }  # fmt: skip
    path = data.labels_2d_camera_path("s", 4)
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps(raw))
    seq = data.sequence("s")
    got = seq.labels_2d_camera(4)
    assert sorted(got) == [0, 1] and len(got[1]) == 0
    np.testing.assert_array_equal(got[0].boxes, [[100.0, 120.5, 130.0, 200.5]])
    assert (got[0].track_id.tolist(), got[0].occlusion.tolist(), got[0].truncated.tolist()) == (
        [5],
        [2],
        [True],
    )
    with pytest.raises(FileNotFoundError, match=r"labels_2d/s_image2\.json"):
        seq.labels_2d_camera(2)
    # both kinds are written by write_labels_2d and read back, the stitched one by either name
    write_labels_2d(data.labels_2d_stitched_path("s"), {0: _boxes_2d(["pedestrian:1"], 3700.0)})
    stitched = seq.labels_2d_stitched()
    np.testing.assert_array_equal(stitched[0].boxes, [[3700.0, 5.0, 3720.0, 60.0]])
    np.testing.assert_array_equal(seq.labels_2d()[0].boxes, stitched[0].boxes)
    write_labels_2d(path, got)
    np.testing.assert_array_equal(seq.labels_2d_camera(4)[0].boxes, got[0].boxes)


def test_correspond_2d_3d_pairs_by_label_id():
    b2 = _boxes_2d(["pedestrian:3", "pedestrian:1", "pedestrian:7"])
    b3 = _boxes_3d(["pedestrian:1", "pedestrian:2", "pedestrian:3"])
    pairs = correspond_2d_3d(b2, b3)
    assert pairs.dtype == np.int64 and pairs.tolist() == [[0, 2], [1, 0]]
    assert correspond_2d_3d(JRDBBoxes2D.empty(), b3).shape == (0, 2)
    assert correspond_2d_3d(b2, JRDBBoxes3D.empty()).shape == (0, 2)
    # same number, other category: not the same object
    assert correspond_2d_3d(_boxes_2d(["cyclist:1"]), b3).shape == (0, 2)
    with pytest.raises(ValueError, match=r"label_id 'pedestrian:3' appears twice in the 3D boxes"):
        correspond_2d_3d(b2, _boxes_3d(["pedestrian:3", "pedestrian:3"]))


def test_correspond_2d_3d_agrees_with_a_double_loop():
    rng = np.random.default_rng(7)
    for _ in range(20):
        ids_2d = [f"pedestrian:{i}" for i in rng.choice(30, rng.integers(0, 12), replace=False)]
        ids_3d = [f"pedestrian:{i}" for i in rng.choice(30, rng.integers(0, 12), replace=False)]
        slow = [[i, j] for i, a in enumerate(ids_2d) for j, b in enumerate(ids_3d) if a == b]
        assert correspond_2d_3d(_boxes_2d(ids_2d), _boxes_3d(ids_3d)).tolist() == slow


def test_label_pairs_per_frame_and_camera(tmp_path):
    data = _layout(tmp_path)
    write_labels_3d(
        data.labels_3d_path("s"),
        {0: _boxes_3d(["pedestrian:1", "pedestrian:2"]), 2: _boxes_3d(["pedestrian:9"])},
    )
    write_labels_2d(
        data.labels_2d_stitched_path("s"),
        {0: _boxes_2d(["pedestrian:2", "pedestrian:4"]), 1: _boxes_2d(["pedestrian:1"])},
    )
    write_labels_2d(data.labels_2d_camera_path("s", 6), {0: _boxes_2d(["pedestrian:1"])})
    seq = data.sequence("s")
    frame0 = seq.label_pairs(0)
    assert frame0.pairs.tolist() == [[0, 1]]
    assert frame0.boxes_2d.label_id[0] == frame0.boxes_3d.label_id[1] == "pedestrian:2"
    assert seq.label_pairs(0, camera=6).pairs.tolist() == [[0, 0]]
    only_2d, only_3d = seq.label_pairs(1), seq.label_pairs(2)
    assert (len(only_2d.boxes_2d), len(only_2d.boxes_3d), only_2d.pairs.shape) == (1, 0, (0, 2))
    assert (len(only_3d.boxes_2d), len(only_3d.boxes_3d), only_3d.pairs.shape) == (0, 1, (0, 2))
    write_labels_2d(data.labels_2d_camera_path("s", 8), {3: _boxes_2d(["pedestrian:1"] * 2)})
    with pytest.raises(
        DataFormatError,
        match=r"s_image8\.json:frame 3: field 'label_id': 'pedestrian:1' labels two objects",
    ):
        seq.label_pairs(3, camera=8)


def test_pointcloud_timestamps_round_trip_and_real_layout(tmp_path):
    data = _layout(tmp_path)
    seq = data.sequence("s")
    assert seq.pointcloud_timestamp(0) is None  # no frames_pc.json
    # as JRDB writes it: one entry per frame, both lidars named with urls
    raw = {
        "data": [
            {
                "frame_id": 0, "timestamp": 1549581000.25,
                "pointclouds": [
                    {"name": "upper_velodyne", "url": "pointclouds/upper_velodyne/s/000000.pcd",
                     "timestamp": 1549581000.25},
                    {"name": "lower_velodyne", "url": "pointclouds/lower_velodyne/s/000000.pcd",
                     "timestamp": 1549581000.2875},
                ],
            },
            {
                "frame_id": 1, "timestamp": 1549581000.3125,
                "pointclouds": [
                    {"name": "upper_velodyne", "url": "pointclouds/upper_velodyne/s/000001.pcd",
                     "timestamp": 1549581000.3125},
                ],
            },
        ]
    }  # fmt: skip
    path = data.pointcloud_timestamps_path("s")
    assert path == tmp_path / "timestamps/s/frames_pc.json"
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps(raw))
    seq = data.sequence("s")
    assert seq.pointcloud_timestamp(0) == 1549581000.25
    assert seq.pointcloud_timestamp(0, "lower_velodyne") == 1549581000.2875
    # an entry without a lower scan falls back to its position and own timestamp
    assert seq.pointcloud_timestamp(1, "lower") == 1549581000.3125
    with pytest.raises(KeyError):
        seq.pointcloud_timestamp(5)
    stamps = read_pointcloud_timestamps(path)
    write_pointcloud_timestamps(tmp_path / "w.json", "s", stamps)
    assert read_pointcloud_timestamps(tmp_path / "w.json") == stamps
    written = json.loads((tmp_path / "w.json").read_text())["data"][0]["pointclouds"][1]
    assert written == {
        "name": "lower_velodyne",
        "url": "pointclouds/lower_velodyne/s/000000.pcd",
        "timestamp": 1549581000.2875,
    }


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (
            lambda d: d["data"][0]["pointclouds"][1].update(timestamp=None),
            r"frames_pc\.json:frame 0: field 'lower_velodyne\.timestamp': entry 0: no numeric",
        ),
        (
            lambda d: d["data"][1]["pointclouds"][0].update(timestamp=float("nan")),
            r"frame 1: field 'upper_velodyne\.timestamp': entry 1: timestamp is nan",
        ),
        (
            lambda d: d["data"][1]["pointclouds"][0].update(url="x/000000.pcd"),
            r"frame 0: field 'upper_velodyne\.url': entry 1: frame listed twice",
        ),
        (lambda d: d.pop("data"), r"frames_pc\.json: field 'data': expected an object"),
    ],
)
def test_bad_pointcloud_timestamps_name_frame_and_field(tmp_path, edit, match):
    stamps = {"upper_velodyne": {0: 1.0, 1: 1.1}, "lower_velodyne": {0: 1.05, 1: 1.15}}
    path = tmp_path / "frames_pc.json"
    write_pointcloud_timestamps(path, "s", stamps)
    tree = json.loads(path.read_text())
    edit(tree)
    path.write_text(json.dumps(tree))
    with pytest.raises(DataFormatError, match=match):
        read_pointcloud_timestamps(path)


def test_image_timestamps_of_a_named_single_camera(tmp_path):
    path = tmp_path / "frames_img.json"
    path.write_text(
        json.dumps(
            {"data": [{"timestamp": 7.0, "cameras": [
                {"name": "stitched_image0", "url": "image_stitched/s/000004.jpg", "timestamp": 7.0},
                {"name": "image2", "url": "image_2/s/000004.jpg", "timestamp": 6.98},
            ]}]}
        )
    )  # fmt: skip
    assert read_image_timestamps(path) == {4: 7.0}
    assert read_image_timestamps(path, camera_name="image2") == {4: 6.98}
