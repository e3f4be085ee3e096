"""KITTI readers/writers: exact values on hand-made files, every bad-input path, and the real files."""

from __future__ import annotations

import numpy as np
import pytest

from tracking.geometry.boxes import points_in_boxes3d
from tracking.geometry.projection import project_boxes3d_pinhole
from tracking.io.errors import DataFormatError
from tracking.io.kitti.calib import format_kitti_calib, parse_kitti_calib, read_kitti_calib
from tracking.io.kitti.detections import (
    detections3d_from_boxes,
    read_pointrcnn_detections,
    read_rrc_detections,
    write_pointrcnn_detections,
    write_rrc_detections,
)
from tracking.io.kitti.labels import (
    KittiObjects,
    read_object_label,
    read_tracking_file,
    write_tracking_file,
)
from tracking.io.kitti.layout import (
    KittiObjectLayout,
    KittiTrackingLayout,
    SeqmapEntry,
    read_seqmap,
    write_seqmap,
)
from tracking.io.kitti.velodyne import read_velodyne, write_velodyne

PED = "0 2 Pedestrian 0 1 -2.523309 1106.1 166.5 1204.4 323.8 1.714062 0.767881 0.972283 6.301919 1.652419 8.455685 -1.900245"
DONTCARE = (
    "0 -1 DontCare -1 -1 -10.000000 219.31 188.49 245.50 218.56 -1000 -1000 -1000 -10 -1 -1 -1"
)


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_tracking_row_values_and_ground_box(tmp_path):
    objs = read_tracking_file(_write(tmp_path, "0000.txt", PED + "\n" + DONTCARE + "\n"))
    assert objs.frame.tolist() == [0, 0] and objs.track_id.tolist() == [2, -1]
    assert objs.type.tolist() == ["Pedestrian", "DontCare"]
    assert objs.occluded.tolist() == [1, -1] and np.isnan(objs.score).all()
    assert objs.has_box3d.tolist() == [True, False]
    assert objs.line.tolist() == [1, 2] and objs.select(~objs.has_box3d).line.tolist() == [2]
    box = objs.select(objs.has_box3d).boxes3d()[0]
    # ground x = camera z, y = -camera x, z = h/2 - camera y; yaw = -ry - pi/2
    np.testing.assert_allclose(
        box,
        [8.455685, -6.301919, 1.714062 / 2 - 1.652419, 0.972283, 0.767881, 1.714062,
         1.900245 - np.pi / 2],
        atol=1e-12,
    )  # fmt: skip
    with pytest.raises(DataFormatError, match=r"row 1 \(frame 0, type DontCare\) has no 3D box"):
        objs.boxes3d()


def test_tracking_round_trip_keeps_values_and_sorts_by_frame(tmp_path):
    rows = "3 7 Car 0 0 0.5 10 20 30 40 1.5 1.6 3.9 1.0 1.7 20.0 0.25 0.9\n"
    rows += "1 4 Car 1 2 -0.5 11 21 31 41 1.4 1.5 3.8 -1.0 1.6 25.0 -0.25 0.8\n"
    objs = read_tracking_file(_write(tmp_path, "r.txt", rows))
    assert objs.score.tolist() == [0.9, 0.8]
    out = tmp_path / "out" / "r.txt"
    write_tracking_file(out, objs)
    back = read_tracking_file(out)
    assert back.frame.tolist() == [1, 3] and back.track_id.tolist() == [4, 7]
    np.testing.assert_allclose(back.hwl_xyz_ry, objs.hwl_xyz_ry[::-1], atol=1e-6)
    # integer truncation levels stay integers (trackeval parses them with int())
    assert out.read_text().split("\n")[0].split()[3:5] == ["1", "2"]


def test_bom_and_crlf_are_tolerated(tmp_path):
    p = tmp_path / "w.txt"
    p.write_bytes(b"\xef\xbb\xbf" + (PED + "\r\n" + DONTCARE + "\r\n").encode())
    assert read_tracking_file(p).track_id.tolist() == [2, -1]


def test_by_frame_and_iter_frames_fill_empty_frames(tmp_path):
    rows = (
        PED.replace("0 2 ", "2 2 ", 1) + "\n" + PED + "\n" + PED.replace("0 2 ", "2 5 ", 1) + "\n"
    )
    objs = read_tracking_file(_write(tmp_path, "s.txt", rows))
    groups = objs.by_frame()
    assert sorted(groups) == [0, 2] and groups[2].track_id.tolist() == [2, 5]
    assert groups[2].line.tolist() == [1, 3]
    frames = list(objs.iter_frames(4))
    assert [f for f, _ in frames] == [0, 1, 2, 3]
    assert [len(r) for _, r in frames] == [1, 0, 2, 0]


def test_empty_files_read_as_no_rows(tmp_path):
    assert len(read_tracking_file(_write(tmp_path, "e.txt", "\n"))) == 0
    assert len(read_rrc_detections(_write(tmp_path, "e2.txt", ""))) == 0
    assert read_pointrcnn_detections(_write(tmp_path, "e3.txt", "")).hwl_xyz_ry.shape == (0, 7)
    assert list(KittiObjects.empty().iter_frames(2))[1][1].boxes2d.shape == (0, 4)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("0 1 Car 0 0 0.5 10 20 30\n", r"e\.txt:line 1: expected 17 to 18 columns"),
        (PED + "\n" + PED + " 0.5\n", r"line 2: rows disagree on the column count: 18 here, 17"),
        (
            "\n" + PED.replace("8.455685", "abc") + "\n",
            r"line 2: field 'z': expected a number, got 'abc'",
        ),
        (
            PED.replace("1.714062", "nan") + "\n",
            r"line 1: field 'h': expected a finite number, got 'nan'",
        ),
        (PED.replace("0 2 ", "0.5 2 ", 1) + "\n", r"field 'frame': expected an integer, got '0.5'"),
    ],
)
def test_bad_tracking_rows_name_line_and_field(tmp_path, text, match):
    with pytest.raises(DataFormatError, match=match):
        read_tracking_file(_write(tmp_path, "e.txt", text))


def test_missing_file_names_what_and_where(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"KITTI tracking file not found: .*nope\.txt"):
        read_tracking_file(tmp_path / "nope.txt")


CALIB = """P0: 700 0 600 0 0 700 170 0 0 0 1 0
P1: 700 0 600 -380 0 700 170 0 0 0 1 0
P2: 700 0 600 45 0 700 170 0.2 0 0 1 0.003
P3: 700 0 600 -340 0 700 170 2 0 0 1 0.003
R_rect 1 0 0 0 1 0 0 0 1
Tr_velo_cam 0 -1 0 0 0 0 -1 -0.08 1 0 0 -0.27
"""


def test_calib_accepts_the_devkit_spelling_and_round_trips():
    calib = parse_kitti_calib(CALIB, "c.txt")
    assert calib.Tr_imu_to_velo is None
    # velodyne x forward -> rectified camera z forward, shifted by Tr's translation
    np.testing.assert_allclose(calib.velo_to_rect().apply([[10.0, 0, 0]]), [[0, -0.08, 9.73]])
    # ... and into the ground frame: x forward, z up
    np.testing.assert_allclose(calib.velo_to_ground().apply([[10.0, 0, 0]]), [[9.73, 0, 0.08]])
    again = parse_kitti_calib(format_kitti_calib(calib), "again")
    np.testing.assert_array_equal(again.P, calib.P)
    np.testing.assert_array_equal(again.Tr_velo_to_cam, calib.Tr_velo_to_cam)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (CALIB.replace("P2: ", "Pz: "), r"c\.txt: field 'P2': missing calibration key"),
        (
            CALIB.replace("R_rect 1 0 0 ", "R_rect 1 0 "),
            r"line 5: field 'R0_rect': expected 9 numbers, got 8",
        ),
        (CALIB.replace("P3: 700", "P3: x"), r"line 4: field 'P3': not a number list"),
        (CALIB.replace("P1: 700", "P1: inf"), r"line 2: field 'P1': non-finite value"),
    ],
)
def test_bad_calib_names_line_and_key(text, match):
    with pytest.raises(DataFormatError, match=match):
        parse_kitti_calib(text, "c.txt")


def test_detection_csvs_round_trip_and_reject_bad_rows(tmp_path):
    p = _write(tmp_path, "d2.txt", "0,1.5,2.5,10.0,20.0,0.9\n4,0,0,5,5,0.1\n")
    d2 = read_rrc_detections(p)
    assert d2.frame.tolist() == [0, 4] and d2.boxes[0].tolist() == [1.5, 2.5, 10.0, 20.0]
    write_rrc_detections(tmp_path / "again.txt", d2)
    np.testing.assert_array_equal(read_rrc_detections(tmp_path / "again.txt").boxes, d2.boxes)
    with pytest.raises(DataFormatError, match=r"line 1: field 'x1': 2D box has x2 < x1"):
        read_rrc_detections(_write(tmp_path, "b.txt", "0,30,2,10,20,0.9\n"))
    with pytest.raises(DataFormatError, match=r"line 1: field 'frame': frame index must be >= 0"):
        read_rrc_detections(_write(tmp_path, "b.txt", "-1,1,2,10,20,0.9\n"))
    row = "0,2,298.3,165.1,458.2,293.4,8.29,1.96,1.81,4.75,-4.57,1.84,13.53,-2.11,-1.78\n"
    d3 = read_pointrcnn_detections(_write(tmp_path, "d3.txt", row))
    assert d3.class_id.tolist() == [2] and d3.hwl_xyz_ry[0, :3].tolist() == [1.96, 1.81, 4.75]
    with pytest.raises(DataFormatError, match=r"field 'type': unknown class id 7"):
        read_pointrcnn_detections(_write(tmp_path, "b.txt", row.replace("0,2,", "0,7,", 1)))
    with pytest.raises(DataFormatError, match=r"field 'w': box size must be > 0, got 0.0"):
        read_pointrcnn_detections(_write(tmp_path, "b.txt", row.replace(",1.81,", ",0,", 1)))
    rebuilt = detections3d_from_boxes(d3.frame, d3.class_id, d3.boxes3d(), d3.boxes2d, d3.score)
    np.testing.assert_allclose(rebuilt.hwl_xyz_ry[:, :6], d3.hwl_xyz_ry[:, :6], atol=1e-12)
    np.testing.assert_allclose(np.cos(rebuilt.hwl_xyz_ry[:, 6] - d3.hwl_xyz_ry[:, 6]), 1.0)
    write_pointrcnn_detections(tmp_path / "d3b.txt", rebuilt)
    np.testing.assert_allclose(
        read_pointrcnn_detections(tmp_path / "d3b.txt").hwl_xyz_ry, d3.hwl_xyz_ry, atol=1e-4
    )


def test_velodyne_round_trip_and_truncated_file(tmp_path):
    pts = np.array([[1.0, 2.0, 3.0, 0.5], [-1.0, 0.0, 0.25, 0.0]])
    write_velodyne(tmp_path / "v.bin", pts)
    np.testing.assert_array_equal(read_velodyne(tmp_path / "v.bin"), pts)
    (tmp_path / "t.bin").write_bytes((tmp_path / "v.bin").read_bytes()[:-4])
    with pytest.raises(DataFormatError, match=r"t\.bin: field 'x y z r': size 28 bytes"):
        read_velodyne(tmp_path / "t.bin")
    bad = pts.copy()
    bad[1, 2] = np.nan
    write_velodyne(tmp_path / "n.bin", bad)
    with pytest.raises(DataFormatError, match=r"field 'z': point 1"):
        read_velodyne(tmp_path / "n.bin")


def test_seqmap_end_is_exclusive(tmp_path):
    write_seqmap(tmp_path / "s.seqmap", [SeqmapEntry("0000", 0, 154)])
    assert (tmp_path / "s.seqmap").read_text() == "0000 empty 000000 000154\n"
    assert read_seqmap(tmp_path / "s.seqmap")[0].n_frames == 154
    with pytest.raises(
        DataFormatError, match=r"line 1: field 'end_frame': end frame 0 must be after"
    ):
        read_seqmap(_write(tmp_path, "b.seqmap", "0000 empty 000000 000000\n"))
    (tmp_path / "label_02").mkdir()
    _write(tmp_path / "label_02", "0003.txt", PED.replace("0 2 ", "9 2 ", 1) + "\n")
    assert KittiTrackingLayout(tmp_path).sequences() == [SeqmapEntry("0003", 0, 10)]


@pytest.mark.data
def test_real_tracking_split_reads_completely(shared_data):
    layout = KittiTrackingLayout(shared_data / "kitti_tracking")
    seqs = layout.sequences()
    assert [s.name for s in seqs] == "0000 0002 0003 0004 0005 0007 0009 0011 0017 0020".split()
    n_rows = 0
    for s in seqs:
        labels = read_tracking_file(layout.labels(s.name))
        assert labels.frame.max() < s.n_frames
        n_rows += len(labels)
        read_kitti_calib(layout.calib(s.name))
        for cls in ("Car", "Pedestrian"):
            read_rrc_detections(layout.detections_2d(cls, s.name))
            read_pointrcnn_detections(layout.detections_3d(cls, s.name))
        ciwt = read_tracking_file(shared_data / "kitti_tracking/trackers_CIWT_2d" / f"{s.name}.txt")
        assert np.isfinite(ciwt.score).all()
    assert n_rows == 1089 + 2098 + 861 + 2012 + 2148 + 3722 + 5301 + 4359 + 1499 + 8896
    labels = read_tracking_file(layout.labels("0000"))
    assert (labels.type == "DontCare").sum() == len(labels) - labels.has_box3d.sum()


@pytest.mark.data
def test_real_calib_projects_pointrcnn_boxes_onto_their_2d_boxes(shared_data):
    """PointRCNN's 2D boxes are its 3D boxes projected: our calib + geometry must agree."""
    layout = KittiTrackingLayout(shared_data / "kitti_tracking")
    for seq in ("0000", "0011"):
        camera = read_kitti_calib(layout.calib(seq)).camera(2, width=1242, height=375)
        dets = read_pointrcnn_detections(layout.detections_3d("Car", seq))
        hull, ok = project_boxes3d_pinhole(camera, dets.boxes3d())
        hull[:, [0, 2]] = hull[:, [0, 2]].clip(0, 1241)
        hull[:, [1, 3]] = hull[:, [1, 3]].clip(0, 374)
        assert ok.all()
        assert np.abs(hull - dets.boxes2d).max() < 0.05  # the files round to 4 decimals


@pytest.mark.data
def test_real_object_frames_lidar_in_3d_box_lands_in_2d_box(shared_data):
    layout = KittiObjectLayout(shared_data / "kitti_object")
    assert layout.indices() == [0, 1, 2]
    for i in layout.indices():
        calib = read_kitti_calib(layout.calib(i))
        labels = read_object_label(layout.label(i))
        labels = labels.select(labels.has_box3d)
        ground = calib.velo_to_ground().apply(read_velodyne(layout.velodyne(i))[:, :3])
        inside = points_in_boxes3d(ground, labels.boxes3d())
        camera = calib.camera(2, width=1242, height=375)
        for k in range(len(labels)):
            uv, ok = camera.project(ground[inside[k]])
            x1, y1, x2, y2 = labels.boxes2d[k] + [-2, -2, 2, 2]
            hit = ok & (uv[:, 0] >= x1) & (uv[:, 0] <= x2) & (uv[:, 1] >= y1) & (uv[:, 1] <= y2)
            assert inside[k].sum() >= 9 and hit.mean() > 0.99, (i, labels.type[k])
    ped = read_object_label(layout.label(0))
    assert ped.type.tolist() == ["Pedestrian"] and np.isnan(ped.score).all()


def _tiny_tracking_root(tmp_path, seqmap_end=None):
    layout = KittiTrackingLayout(tmp_path)
    layout.calib("0001").parent.mkdir(parents=True)
    layout.calib("0001").write_text(CALIB)
    layout.detections_2d("Car", "0001").parent.mkdir(parents=True)
    layout.detections_2d("Car", "0001").write_text("0,1,2,3,4,0.5\n2,5,6,7,8,0.7\n2,1,1,2,2,0.2\n")
    layout.detections_3d("Car", "0001").parent.mkdir(parents=True)
    layout.detections_3d("Car", "0001").write_text(
        "1,2,298.3,165.1,458.2,293.4,8.29,1.5,1.6,4.0,-4.0,1.7,13.0,0.0,-1.78\n"
    )
    if seqmap_end is not None:
        write_seqmap(layout.seqmap(), [SeqmapEntry("0001", 0, seqmap_end)])
    return layout


def test_sequence_serves_every_frame_in_ground_frame(tmp_path):
    from tracking.io.kitti.sequence import DEFAULT_IMAGE_SIZE, load_kitti_sequence

    seq = load_kitti_sequence(_tiny_tracking_root(tmp_path, seqmap_end=5), "0001", "Car")
    frames = list(seq.frames())
    assert seq.n_frames == 5 and [f.frame for f in frames] == [0, 1, 2, 3, 4]
    assert [len(f.boxes2d) for f in frames] == [1, 0, 2, 0, 0]
    assert [len(f.boxes3d) for f in frames] == [0, 1, 0, 0, 0]
    np.testing.assert_allclose(
        frames[1].boxes3d, [[13.0, 4.0, 0.75 - 1.7, 4.0, 1.6, 1.5, -np.pi / 2]]
    )
    assert frames[2].scores2d.tolist() == [0.7, 0.2] and seq.labels is None
    assert (seq.camera.width, seq.camera.height) == DEFAULT_IMAGE_SIZE
    with pytest.raises(
        ValueError, match=r"sequence 0001: frame 2 in its files lies past the seqmap's 2"
    ):
        load_kitti_sequence(_tiny_tracking_root(tmp_path / "b", seqmap_end=2), "0001", "Car")
    assert load_kitti_sequence(_tiny_tracking_root(tmp_path / "c"), "0001", "Car").n_frames == 3


def test_images_decode_and_header_size(tmp_path):
    import cv2

    from tracking.io.images import png_size, read_image_rgb

    bgr = np.zeros((4, 6, 3), np.uint8)
    bgr[..., 0] = 255  # blue in OpenCV's order
    cv2.imwrite(str(tmp_path / "i.png"), bgr)
    assert png_size(tmp_path / "i.png") == (6, 4)
    assert read_image_rgb(tmp_path / "i.png")[0, 0].tolist() == [0, 0, 255]
    (tmp_path / "x.png").write_bytes(b"not an image at all, no")
    with pytest.raises(DataFormatError, match=r"x\.png: not a decodable"):
        read_image_rgb(tmp_path / "x.png")
    with pytest.raises(DataFormatError, match=r"x\.png: not a PNG file"):
        png_size(tmp_path / "x.png")


@pytest.mark.data
def test_real_sequence_counts(shared_data):
    from tracking.io.kitti.sequence import load_kitti_sequence

    layout = KittiTrackingLayout(shared_data / "kitti_tracking")
    seq = load_kitti_sequence(layout, "0000", "Car")
    frames = list(seq.frames())
    assert seq.n_frames == 154 and len(frames) == 154
    assert (
        sum(len(f.boxes3d) for f in frames) == 1054 and sum(len(f.boxes2d) for f in frames) == 513
    )
    assert len(seq.labels) == 1089


def _trackeval_hota(tmp_path, gt_file, objs, n_frames):
    import dataclasses
    import shutil

    trackeval = pytest.importorskip("trackeval")
    gt = tmp_path / "gt"
    (gt / "label_02").mkdir(parents=True)
    shutil.copy(gt_file, gt / "label_02" / "0000.txt")
    write_seqmap(gt / "evaluate_tracking.seqmap.train", [SeqmapEntry("0000", 0, n_frames)])
    write_tracking_file(
        tmp_path / "trk/ours/data/0000.txt", dataclasses.replace(objs, score=np.ones(len(objs)))
    )
    cfg = trackeval.Evaluator.get_default_eval_config()
    quiet = dict(PRINT_RESULTS=False, PRINT_CONFIG=False, TIME_PROGRESS=False, OUTPUT_SUMMARY=False)
    cfg.update(quiet, OUTPUT_DETAILED=False, PLOT_CURVES=False, DISPLAY_LESS_PROGRESS=True)
    dcfg = trackeval.datasets.Kitti2DBox.get_default_dataset_config()
    dcfg.update(
        GT_FOLDER=str(gt),
        TRACKERS_FOLDER=str(tmp_path / "trk"),
        SPLIT_TO_EVAL="train",
        PRINT_CONFIG=False,
    )
    res, _ = trackeval.Evaluator(cfg).evaluate(
        [trackeval.datasets.Kitti2DBox(dcfg)], [trackeval.metrics.HOTA(), trackeval.metrics.CLEAR()]
    )
    r = res["Kitti2DBox"]["ours"]["COMBINED_SEQ"]
    return {c: (float(np.mean(r[c]["HOTA"]["HOTA"])), int(r[c]["CLEAR"]["IDSW"])) for c in r}


@pytest.mark.data
def test_trackeval_reads_what_we_write(shared_data, tmp_path):
    """The labels of 0000, rewritten by ``write_tracking_file`` as a tracker's output, score
    perfectly in trackeval; with the ids changed half-way they do not."""
    gt_file = shared_data / "kitti_tracking/label_02/0000.txt"
    objs = read_tracking_file(gt_file)
    objs = objs.select(objs.type != "DontCare")
    assert _trackeval_hota(tmp_path / "a", gt_file, objs, 154) == {
        "car": (1.0, 0),
        "pedestrian": (1.0, 0),
    }
    switched = objs.select(np.arange(len(objs)))
    switched.track_id[switched.frame >= 135] += 1000  # cars live in frames 109-153
    hota = _trackeval_hota(tmp_path / "b", gt_file, switched, 154)
    assert hota["car"][0] < 0.9 and hota["car"][1] > 0
