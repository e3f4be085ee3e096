"""ground.z_m: 3D boxes stood on the ground, their height from the highest LiDAR point in their
column (tracking/ground.py, tracking.geometry.boxes.box_top_z), and its fit on labels."""

from __future__ import annotations

import json
import logging

import numpy as np
import pytest

from tracking.config import ConfigError, GroundConfig, TrackerConfig, load_preset
from tracking.geometry.boxes import box_top_z
from tracking.ground import stand_on_ground
from tracking.tracker import Tracker
from tracking.types import Detections3D, FrameInput, TrackerInputError

GROUND = {"ground.z_m": -0.95, "ground.top_offset_m": 0.1}


def _column_top_loop(pts, boxes, margin, headroom):
    """The obvious slow version: every point against every box's grown, raised column."""
    out = []
    for b in boxes:
        c, s = np.cos(b[6]), np.sin(b[6])
        best = np.nan
        for p in pts:
            dx, dy = p[0] - b[0], p[1] - b[1]
            along, across = c * dx + s * dy, -s * dx + c * dy
            inside = (
                abs(along) <= b[3] / 2 + margin
                and abs(across) <= b[4] / 2 + margin
                and b[2] - b[5] / 2 <= p[2] <= b[2] + b[5] / 2 + headroom
            )
            if inside and not p[2] <= best:
                best = p[2]
        out.append(best)
    return np.array(out)


def test_box_top_z_matches_a_loop_and_ignores_the_point_order():
    rng = np.random.default_rng(5)
    pts = np.column_stack([rng.uniform(-3, 3, (800, 2)), rng.uniform(-1.2, 1.6, 800), np.ones(800)])
    boxes = np.array(
        [[0.0, 0, 0, 0.6, 0.5, 1.7, 0.4], [1.5, -1, -0.1, 0.7, 0.6, 1.6, -2.0],
         [9.0, 9, 0, 0.6, 0.6, 1.7, 0.0]]  # nothing near: NaN
    )  # fmt: skip
    slow = _column_top_loop(pts, boxes, 0.05, 0.5)
    assert np.isfinite(slow[:2]).all() and np.isnan(slow[2])
    np.testing.assert_array_equal(box_top_z(pts, boxes), slow)
    np.testing.assert_array_equal(box_top_z(pts[::-1], boxes), slow)
    np.testing.assert_array_equal(
        box_top_z(pts, boxes, margin=0.2, headroom=0.0), _column_top_loop(pts, boxes, 0.2, 0.0)
    )
    assert np.isnan(box_top_z(np.zeros((0, 4)), boxes)).all()
    assert box_top_z(pts, np.zeros((0, 7))).shape == (0,)


def test_box_top_z_reaches_margin_and_headroom_exactly():
    box = np.array([[2.0, 0.0, 0.0, 0.6, 0.6, 1.6, 0.0]])  # top at 0.8, bottom at -0.8

    def top(*p):
        return box_top_z(np.array([p]), box)[0]

    assert top(2.0, 0.35, 1.3) == 1.3  # 0.05 past the side, at the headroom's limit: inside
    assert np.isnan(top(2.0, 0.36, 1.0))  # past the margin
    assert np.isnan(top(2.0, 0.0, 1.31))  # above the headroom (an overhang, a ceiling)
    assert np.isnan(top(2.0, 0.0, -0.81))  # below the box's bottom


def test_stand_on_ground_exact_values():
    cfg = GroundConfig(z_m=-0.95, top_offset_m=0.1, min_height_m=1.3, max_height_m=2.2)
    boxes = np.array(
        [[3.0, 1.0, 0.2, 0.6, 0.5, 1.5, 0.3],   # head seen at 0.75: h 1.8, z -0.05
         [4.0, 0.0, -0.1, 0.6, 0.5, 1.7, 0.0],  # empty column: own height 1.7, z -0.1
         [5.0, 0.0, 0.0, 0.6, 0.5, 1.6, 0.0],   # top 0.2: h 1.25 < 1.3, own height
         [6.0, 0.0, 0.0, 0.6, 0.5, 1.6, 0.0]]   # top 1.3: h 2.35 > 2.2, own height
    )  # fmt: skip
    out, used = stand_on_ground(boxes, np.array([0.75, np.nan, 0.2, 1.3]), cfg)
    assert used.tolist() == [True, False, False, False]
    np.testing.assert_allclose(out[:, 5], [1.8, 1.7, 1.6, 1.6])
    np.testing.assert_allclose(out[:, 2], [-0.05, -0.1, -0.15, -0.15])
    np.testing.assert_array_equal(out[:, [0, 1, 3, 4, 6]], boxes[:, [0, 1, 3, 4, 6]])
    assert boxes[0, 5] == 1.5  # the input is not changed
    with pytest.raises(ValueError, match="ground.z_m is None"):
        stand_on_ground(boxes, np.zeros(4), GroundConfig())


def test_ground_config_is_checked():
    TrackerConfig.from_dict({"ground": {"z_m": -0.95}})
    for bad, msg in (
        ({"z_m": float("nan")}, "z_m: nan must be a finite number"),
        ({"z_m": -0.95, "top_offset_m": float("inf")}, "top_offset_m: inf must be a finite"),
        ({"min_height_m": 2.0, "max_height_m": 1.5}, "min_height_m 2.0 must be below"),
        ({"min_height_m": 0.0}, "min_height_m: 0.0 must be a number > 0"),
    ):
        with pytest.raises(ConfigError, match=msg):
            TrackerConfig.from_dict({"ground": bad})
    assert load_preset("jrdb").ground.z_m is None  # off unless a preset sets it


def _walker(f: int, top: float | None, box_h: float = 1.5) -> FrameInput:
    """One person walking along x at 1 m/s (15 fps) with an F-PointNet-like box."""
    b = np.array([[3.0 + f / 15, 1.0, 0.3, 0.6, 0.5, box_h, 0.0]])
    tz = None if top is None else np.array([top])
    return FrameInput(f, Detections3D(b, np.ones(1), top_z=tz))


def _jrdb(**over):
    return load_preset("jrdb").override(
        {"association.use_appearance": False, "kalman.frame_period_s": 1 / 15, **over}
    )


def test_tracker_reports_boxes_standing_on_the_ground():
    trk = Tracker(_jrdb(**GROUND))
    sets = [trk.step(_walker(f, 0.75)) for f in range(12)]
    last = sets[-1]
    assert len(last.ids) == 1
    # the head at 0.75 + 0.1 above the ground at -0.95: h 1.8, centre -0.05 (the filter has
    # converged from the first box, which it was given already on the ground)
    assert last.boxes[0, 5] == pytest.approx(1.8, abs=1e-9)
    assert last.boxes[0, 2] == pytest.approx(-0.05, abs=1e-9)
    assert trk.stats.ground_top_heights == 12 and trk.stats.ground_own_heights == 0
    off = Tracker(_jrdb())
    plain = [off.step(_walker(f, 0.75)) for f in range(12)][-1]
    assert plain.boxes[0, 5] == pytest.approx(1.5, abs=1e-9)  # the rule is off by default
    assert plain.boxes[0, 2] == pytest.approx(0.3, abs=1e-9)


def test_tracker_counts_and_warns_about_detections_without_top_z(caplog):
    trk = Tracker(_jrdb(**GROUND))
    with caplog.at_level(logging.WARNING, logger="tracking.tracker"):
        sets = [trk.step(_walker(f, None)) for f in range(6)]
    assert sets[-1].boxes[0, 2] == pytest.approx(0.3, abs=1e-9)  # left as they are
    assert trk.stats.ground_rows_without_top_z == 6 and trk.stats.ground_top_heights == 0
    warned = [r for r in caplog.records if "carry no top_z" in r.getMessage()]
    assert len(warned) == 1  # once, not per frame
    with pytest.raises(TrackerInputError, match=r"frame 0: dets3d.top_z row 0 is inf"):
        Tracker(_jrdb(**GROUND)).step(_walker(0, float("inf")))
    with pytest.raises(TrackerInputError, match=r"frame 0: dets3d.top_z must be \(1,\)"):
        bad = _walker(0, 0.7)
        bad.dets3d.top_z = np.zeros(2)
        Tracker(_jrdb(**GROUND)).step(bad)


def test_tracker2d_rejects_the_ground_rule():
    from tracking.tracker2d import Tracker2D

    with pytest.raises(ConfigError, match="ground.z_m=-0.95"):
        Tracker2D(load_preset("kitti_2d").override({"ground.z_m": -0.95}))


def test_npz_round_trip_keeps_column_tops(tmp_path):
    from tracking.runners.npz import DetectionsFileError, read_detections_npz, write_detections_npz
    from tracking.types import Detections2D

    b3 = np.array([[5.0, 1, 0, 1, 1, 1, 0.2], [7.0, -1, 0, 2, 1, 1, 0.0]])
    frames = [
        FrameInput(0, Detections3D(b3, np.ones(2), top_z=np.array([0.7, np.nan]),
                                   centroid=np.array([[4.9, 1.0], [np.nan, np.nan]])),
                   Detections2D(np.array([[5.0, 5, 9, 9]]), np.array([0.5]))),
        FrameInput(1),
        FrameInput(2, Detections3D(b3[:1], np.ones(1), top_z=np.array([0.8]),
                                   centroid=np.array([[5.1, 0.9]]))),
    ]  # fmt: skip
    write_detections_npz(tmp_path / "s.npz", frames, "s")
    with np.load(tmp_path / "s.npz") as z:
        np.testing.assert_array_equal(z["box_top_z"], [0.7, np.nan, np.nan, 0.8])
        np.testing.assert_array_equal(z["box_centroid"][[0, 3]], [[4.9, 1.0], [5.1, 0.9]])
        assert np.isnan(z["box_centroid"][1:3]).all()  # the empty box, the 2D-only row
    _, back = read_detections_npz(tmp_path / "s.npz")
    np.testing.assert_array_equal(back[0].dets3d.top_z, [0.7, np.nan])
    assert back[2].dets3d.top_z.tolist() == [0.8] and back[1].dets3d.top_z.tolist() == []
    z = dict(np.load(tmp_path / "s.npz"))
    np.savez(tmp_path / "bad.npz", **{**z, "box_top_z": np.ones(4, np.int64)})
    with pytest.raises(DetectionsFileError, match="bad.npz: key 'box_top_z' must hold float"):
        read_detections_npz(tmp_path / "bad.npz")
    del z["box_top_z"]
    np.savez(tmp_path / "old.npz", **z)
    assert read_detections_npz(tmp_path / "old.npz")[1][0].dets3d.top_z is None


def test_block_detections_save_their_column_tops(tmp_path):
    from tracking.pipeline.detection_block import FrameDetections
    from tracking.pipeline.results import write_detections_npz as write_block
    from tracking.runners.npz import read_detections_npz

    f = np.zeros((2, 2), np.float32)
    b3 = np.tile([5.0, 1, 0, 1, 1, 1, 0], (2, 1))
    det = FrameDetections(
        np.tile([1.0, 2, 3, 4], (2, 1)), np.ones(2), f, np.ones(2, bool), b3, f, f,
        np.array([4, 30]), np.array([0.6, np.nan]),
    )  # fmt: skip
    write_block(tmp_path / "s.npz", "s", [0], [det])
    _, back = read_detections_npz(tmp_path / "s.npz")
    np.testing.assert_array_equal(back[0].dets3d.top_z, [0.6, np.nan])
    np.testing.assert_array_equal(det.to_frame_input(0).dets3d.top_z, [0.6, np.nan])


def test_calibrate_boxes_on_a_generated_set(load_script, tmp_path):
    """The fit on labels and scans: the generator's floor (the base frame 0.95 m above it), an
    offset of a few centimetres (the beams' spacing below the head's top), a height range that
    holds every label."""
    from datamodules.sample import SampleSetConfig, generate_sample_set
    from tracking.io.jrdb.labels import read_labels_3d
    from tracking.io.jrdb.splits import read_split

    root = tmp_path / "set"
    generate_sample_set(root, SampleSetConfig(sequences=2, frames=6, width=376, seed=4))
    split = read_split(root, "train")
    fit = load_script("tune_jrdb").calibrate_boxes(root, "train", frame_stride=1)
    ov = fit["overrides"]
    assert ov["ground.z_m"] == -0.95 and fit["bottom_std_m"] == 0.0
    assert 0.0 < ov["ground.top_offset_m"] < 0.3 and fit["with_top_point"] > 0
    # the points lie on the near surface: the centre is a few centimetres further along the ray
    assert 0.0 < ov["centroid.radial_offset_m"] < 0.3 and fit["with_centroid"] > 0
    h = np.concatenate(
        [read_labels_3d(root / "labels" / "labels_3d" / f"{n}.json")[f].boxes[:, 5]
         for n in split for f in range(6)]
    )  # fmt: skip
    assert ov["ground.min_height_m"] < h.min() and ov["ground.max_height_m"] > h.max()
    assert fit["n_boxes"] == len(h)


# ---------------------------------------------------------------- centroid.radial_offset_m


def test_box_centroid_xy_matches_a_loop_and_ignores_the_point_order():
    from tracking.geometry.boxes import box_centroid_xy, points_in_boxes3d

    rng = np.random.default_rng(8)
    pts = np.column_stack([rng.uniform(-3, 3, (900, 2)), rng.uniform(-1, 1, 900), np.ones(900)])
    boxes = np.array(
        [[0.5, 0.2, 0, 0.8, 0.6, 1.7, 0.7], [-1.5, 1, 0, 1.0, 0.5, 1.6, -2.0],
         [9.0, 9, 0, 0.6, 0.6, 1.7, 0.0]]  # empty: NaN
    )  # fmt: skip
    slow = []
    for b in boxes:
        inside = [p[:2] for p in pts if points_in_boxes3d(p[:3], b)[0, 0]]
        slow.append(np.mean(inside, axis=0) if inside else [np.nan, np.nan])
    np.testing.assert_allclose(box_centroid_xy(pts, boxes), slow, rtol=0, atol=1e-12)
    np.testing.assert_allclose(box_centroid_xy(pts[::-1], boxes), slow, rtol=0, atol=1e-12)
    assert np.isnan(box_centroid_xy(np.zeros((0, 4)), boxes)).all()
    assert box_centroid_xy(pts, np.zeros((0, 7))).shape == (0, 2)


def test_box_point_stats_equal_the_three_statistics_one_by_one():
    from tracking.geometry.boxes import box_centroid_xy, box_point_counts, box_point_stats

    rng = np.random.default_rng(11)
    pts = np.column_stack([rng.uniform(-3, 3, (700, 2)), rng.uniform(-1.2, 1.6, 700), np.ones(700)])
    boxes = np.array(
        [[0.0, 0, 0, 0.6, 0.5, 1.7, 0.4], [1.5, -1, -0.1, 0.7, 0.6, 1.6, -2.0],
         [9.0, 9, 0, 0.6, 0.6, 1.7, 0.0]]
    )  # fmt: skip
    stats = box_point_stats(pts, boxes)
    assert stats.counts.tolist() == box_point_counts(pts, boxes).tolist() and stats.counts[0] > 0
    np.testing.assert_array_equal(stats.top_z, box_top_z(pts, boxes))
    np.testing.assert_array_equal(stats.centroid, box_centroid_xy(pts, boxes))
    assert np.isnan(stats.top_z[2]) and np.isnan(stats.centroid[2]).all()


def test_move_to_centroid_exact_values():
    from tracking.centroid import move_to_centroid
    from tracking.config import CentroidConfig

    boxes = np.array(
        [[3.2, 4.1, 0.1, 0.6, 0.5, 1.7, 0.3],  # points' mean (3, 4), 5 m out: pushed 0.1 m on
         [1.0, 1.0, 0.0, 0.6, 0.5, 1.7, 0.0],  # an empty box: kept
         [0.1, 0.0, 0.0, 0.6, 0.5, 1.7, 0.0]]  # a centroid on the sensor (no ray): kept
    )  # fmt: skip
    cen = np.array([[3.0, 4.0], [np.nan, np.nan], [0.0, 0.0]])
    out, moved = move_to_centroid(boxes, cen, CentroidConfig(radial_offset_m=0.1))
    assert moved.tolist() == [True, False, False]
    np.testing.assert_allclose(out[0], [3.06, 4.08, 0.1, 0.6, 0.5, 1.7, 0.3], atol=1e-12)
    np.testing.assert_array_equal(out[1:], boxes[1:])
    half, _ = move_to_centroid(boxes, cen, CentroidConfig(radial_offset_m=0.1, weight=0.5))
    np.testing.assert_allclose(half[0, :2], [3.13, 4.09], atol=1e-12)
    with pytest.raises(ValueError, match="radial_offset_m is None"):
        move_to_centroid(boxes, cen, CentroidConfig())


def test_centroid_config_is_checked():
    TrackerConfig.from_dict({"centroid": {"radial_offset_m": 0.09}})
    for bad, msg in (
        ({"radial_offset_m": float("nan")}, "radial_offset_m: nan must be a finite number"),
        ({"weight": 0.0}, "weight: 0.0 must be a number > 0"),
        ({"weight": 1.5}, r"weight: 1.5 must be in \(0, 1\]"),
    ):
        with pytest.raises(ConfigError, match=msg):
            TrackerConfig.from_dict({"centroid": bad})
    assert load_preset("jrdb").centroid.radial_offset_m is None


def test_tracker_centres_boxes_on_their_points(caplog):
    """A person standing at (4, 3) whose box is 0.3 m off: its points' mean (3.92, 2.94), pushed
    0.1 m along the ray, is where the tracker reports it; without a centroid the box stays."""
    cfg = _jrdb(**{"centroid.radial_offset_m": 0.1})

    def frame(f, centroid):
        b = np.array([[4.3, 3.0, 0.0, 0.6, 0.5, 1.7, 0.0]])
        c = None if centroid is None else np.array([centroid])
        return FrameInput(f, Detections3D(b, np.ones(1), centroid=c))

    trk = Tracker(cfg)
    last = [trk.step(frame(f, [3.92, 2.94])) for f in range(8)][-1]
    np.testing.assert_allclose(last.boxes[0, :2], [4.0, 3.0], atol=1e-9)
    assert trk.stats.centroid_moved == 8 and trk.stats.centroid_empty_boxes == 0
    bare = Tracker(cfg)
    with caplog.at_level(logging.WARNING, logger="tracking.tracker"):
        kept = [bare.step(frame(f, None)) for f in range(8)][-1]
    np.testing.assert_allclose(kept.boxes[0, :2], [4.3, 3.0], atol=1e-9)
    assert bare.stats.centroid_rows_without_centroid == 8
    assert len([r for r in caplog.records if "carry no centroid" in r.getMessage()]) == 1
    empty = Tracker(cfg)
    empty.step(frame(0, [np.nan, np.nan]))  # a box without points: kept, counted
    assert empty.stats.centroid_empty_boxes == 1 and empty.stats.centroid_moved == 0
    for bad, msg in (([np.inf, 1.0], r"row 0 is \[inf, 1.0\]"), ([np.nan, 1.0], r"row 0 is \[nan")):
        with pytest.raises(TrackerInputError, match=r"frame 0: dets3d.centroid " + msg):
            Tracker(cfg).step(frame(0, bad))
    with pytest.raises(ConfigError, match="centroid.radial_offset_m=0.1"):
        from tracking.tracker2d import Tracker2D

        Tracker2D(load_preset("kitti_2d").override({"centroid.radial_offset_m": 0.1}))


def test_npz_and_block_keep_point_centroids(tmp_path):
    from tracking.pipeline.detection_block import FrameDetections
    from tracking.pipeline.results import write_detections_npz as write_block
    from tracking.runners.npz import DetectionsFileError, read_detections_npz

    f = np.zeros((2, 2), np.float32)
    b3 = np.tile([5.0, 1, 0, 1, 1, 1, 0], (2, 1))
    cen = np.array([[4.9, 1.1], [np.nan, np.nan]])
    det = FrameDetections(
        np.tile([1.0, 2, 3, 4], (2, 1)), np.ones(2), f, np.ones(2, bool), b3, f, f,
        np.array([4, 30]), np.array([0.6, np.nan]), cen,
    )  # fmt: skip
    np.testing.assert_array_equal(det.to_frame_input(0).dets3d.centroid, cen)
    write_block(tmp_path / "s.npz", "s", [0, 1], [det, det])
    _, back = read_detections_npz(tmp_path / "s.npz")
    np.testing.assert_array_equal(back[1].dets3d.centroid, cen)
    z = dict(np.load(tmp_path / "s.npz"))
    np.savez(tmp_path / "bad.npz", **{**z, "box_centroid": np.ones((4, 3))})
    with pytest.raises(
        DetectionsFileError, match=r"bad.npz: key 'box_centroid' must be \(R, \(2,\)\)"
    ):
        read_detections_npz(tmp_path / "bad.npz")


def test_calibrate_boxes_refuses_a_split_without_boxes_or_points(load_script, tmp_path):
    """No labelled box, or no LiDAR scans: a clear refusal naming the split, not a numpy error
    on an empty array or a NaN fit."""
    import shutil

    from datamodules.sample import SampleSetConfig, generate_sample_set

    tune = load_script("tune_jrdb")
    root = tmp_path / "set"
    generate_sample_set(root, SampleSetConfig(sequences=2, frames=3, width=376, seed=4))
    shutil.rmtree(root / "pointclouds")
    with pytest.raises(SystemExit, match=r"split 'train': of \d+ labelled boxes, 0 have a LiDAR"):
        tune.calibrate_boxes(root, "train", frame_stride=1)
    from tracking.io.jrdb.splits import read_split

    for name in read_split(root, "train"):  # every frame listed, no object in any
        path = root / "labels" / "labels_3d" / f"{name}.json"
        frames = json.loads(path.read_text())["labels"]
        path.write_text(json.dumps({"labels": {f: [] for f in frames}}))
    with pytest.raises(SystemExit, match="split 'train': no labelled 3D box"):
        tune.calibrate_boxes(root, "train", frame_stride=1)
