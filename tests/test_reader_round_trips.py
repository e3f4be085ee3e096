"""Writers and readers agree on arbitrary content (hypothesis), within the written precision."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from tracking.io.jrdb.labels import JRDBBoxes3D, read_labels_3d, write_labels_3d
from tracking.io.jrdb.pcd import read_pcd, write_pcd
from tracking.io.kitti.labels import KittiObjects, read_tracking_file, write_tracking_file

finite32 = st.floats(-1e4, 1e4, allow_nan=False, width=32)


@settings(max_examples=25, deadline=None)
@given(
    n=st.integers(0, 40),
    encoding=st.sampled_from(["ascii", "binary", "binary_compressed"]),
    seed=st.integers(0, 2**31),
    dtype=st.sampled_from([np.float32, np.float64, np.uint8, np.int16, np.uint32]),
)
def test_pcd_round_trip(tmp_path_factory, n, encoding, seed, dtype):
    rng = np.random.default_rng(seed)
    cols = {
        "x": rng.normal(size=n).astype(np.float32),
        "extra": (rng.uniform(0, 100, size=n)).astype(dtype),
        "pair": rng.integers(-5, 5, size=(n, 2)).astype(np.int32),
    }
    path = tmp_path_factory.mktemp("pcd") / "c.pcd"
    write_pcd(path, cols, encoding=encoding)
    back = read_pcd(path)
    for k, v in cols.items():
        assert back.columns[k].dtype == v.dtype
        np.testing.assert_array_equal(back.columns[k].reshape(v.shape), v)


@settings(max_examples=25, deadline=None)
@given(
    rows=arrays(np.float64, (st.integers(1, 12).map(lambda n: (n, 12))), elements=finite32),
    frames=st.lists(st.integers(0, 50), min_size=12, max_size=12),
)
def test_kitti_tracking_round_trip(tmp_path_factory, rows, frames):
    n = len(rows)
    sizes = np.abs(rows[:, 4:7]) + 0.1
    objs = KittiObjects(
        frame=np.array(frames[:n], np.int64),
        track_id=np.arange(n, dtype=np.int64),
        type=np.array(["Car"] * n),
        truncated=np.zeros(n),
        occluded=np.ones(n, np.int64),
        alpha=rows[:, 0],
        boxes2d=np.sort(rows[:, 1:3], axis=1).repeat(2, axis=1)[:, [0, 2, 1, 3]],
        hwl_xyz_ry=np.column_stack([sizes, rows[:, 7:11]]),
        score=rows[:, 11],
    )
    path = tmp_path_factory.mktemp("kitti") / "r.txt"
    write_tracking_file(path, objs)
    back = read_tracking_file(path)
    order = np.argsort(objs.frame, kind="stable")
    assert back.frame.tolist() == objs.frame[order].tolist()
    assert back.track_id.tolist() == objs.track_id[order].tolist()
    # 6 decimals written: absolute error below 5e-7 (plus float noise)
    np.testing.assert_allclose(back.hwl_xyz_ry, objs.hwl_xyz_ry[order], atol=6e-7, rtol=0)
    np.testing.assert_allclose(back.score, objs.score[order], atol=6e-7, rtol=0)


@settings(max_examples=25, deadline=None)
@given(
    boxes=arrays(np.float64, st.integers(0, 6).map(lambda n: (n, 7)), elements=finite32),
)
def test_jrdb_labels_3d_round_trip(tmp_path_factory, boxes):
    boxes = boxes.copy()
    boxes[:, 3:6] = np.abs(boxes[:, 3:6]) + 0.01
    boxes[:, 6] = (boxes[:, 6] + np.pi) % (2 * np.pi) - np.pi
    n = len(boxes)
    labels = JRDBBoxes3D(
        label_id=np.array([f"pedestrian:{k}" for k in range(n)], dtype=np.str_).reshape(-1),
        track_id=np.arange(n, dtype=np.int64),
        boxes=boxes,
        num_points=np.arange(n, dtype=np.int64),
        observation_angle=np.full(n, np.nan),
    )
    path = tmp_path_factory.mktemp("jrdb") / "l.json"
    write_labels_3d(path, {7: labels})
    back = read_labels_3d(path)[7]
    np.testing.assert_allclose(back.boxes, boxes, atol=1e-12)
    assert back.track_id.tolist() == list(range(n))
