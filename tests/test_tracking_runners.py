"""Batch runners: NPZ round trip and errors, KITTI 2D-3D pairing, the CLI on real KITTI files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from jrmot_train.track import main as track_main
from tracking.runners.kitti import pair_2d_3d
from tracking.runners.npz import DetectionsFileError, read_detections_npz, write_detections_npz
from tracking.types import Detections2D, Detections3D, FrameInput


def test_pairing_takes_the_best_overlaps_above_the_threshold():
    p3 = np.array([[0.0, 0, 10, 10], [20, 0, 30, 10], [100, 100, 110, 110]])
    rrc = np.array([[21.0, 0, 31, 10], [0.5, 0, 10.5, 10], [50, 50, 60, 60]])
    r, c = pair_2d_3d(p3, rrc, 0.5)
    assert sorted(zip(r.tolist(), c.tolist(), strict=True)) == [(0, 1), (1, 0)]
    r, c = pair_2d_3d(p3, np.zeros((0, 4)), 0.5)
    assert len(r) == 0


def test_npz_round_trip(tmp_path):
    b3 = np.array([[5.0, 1, 0, 1, 1, 1, 0.2], [7.0, -1, 0, 2, 1, 1, 0.0]])
    frames = [
        FrameInput(
            0,
            Detections3D(b3, np.array([0.9, 0.8]), np.array([[1.0, 2, 3, 4], [np.nan] * 4])),
            Detections2D(np.array([[5.0, 5, 9, 9]]), np.array([0.5])),
        ),
        FrameInput(1),
        FrameInput(2, Detections3D(b3[:1], np.array([0.7]), np.array([[1.0, 2, 3, 4]]))),
    ]
    path = tmp_path / "seq.npz"
    write_detections_npz(path, frames, "seq")
    name, back = read_detections_npz(path)
    assert name == "seq" and [f.frame for f in back] == [0, 1, 2]
    np.testing.assert_array_equal(back[0].dets3d.boxes, b3)
    np.testing.assert_array_equal(back[0].dets3d.boxes2d, frames[0].dets3d.boxes2d)
    np.testing.assert_array_equal(back[0].dets2d.boxes, [[5.0, 5, 9, 9]])
    assert len(back[1].dets3d) == 0 and len(back[2].dets3d) == 1


def test_npz_round_trip_keeps_box_point_counts(tmp_path):
    b3 = np.array([[5.0, 1, 0, 1, 1, 1, 0.2], [7.0, -1, 0, 2, 1, 1, 0.0]])
    b2 = np.array([[1.0, 2, 3, 4], [5.0, 6, 7, 8]])
    frames = [
        FrameInput(0, Detections3D(b3, np.ones(2), b2, points=np.array([3, 40])),
                   Detections2D(np.array([[5.0, 5, 9, 9]]), np.array([0.5]))),
        FrameInput(1),
        FrameInput(2, Detections3D(b3[:1], np.ones(1), b2[:1], points=np.array([7]))),
    ]  # fmt: skip
    write_detections_npz(tmp_path / "s.npz", frames, "s")
    with np.load(tmp_path / "s.npz") as z:
        assert z["box_points"].tolist() == [3, 40, 0, 7]  # the 2D-only row counts 0
    _, back = read_detections_npz(tmp_path / "s.npz")
    assert back[0].dets3d.points.tolist() == [3, 40] and back[2].dets3d.points.tolist() == [7]
    assert back[1].dets3d.points.tolist() == []
    # files without the key (saved before 2026-12-24) read as unknown counts
    frames[0].dets3d.points = frames[2].dets3d.points = None
    write_detections_npz(tmp_path / "old.npz", frames, "old")
    _, old = read_detections_npz(tmp_path / "old.npz")
    assert old[0].dets3d.points is None
    z = dict(np.load(tmp_path / "s.npz"))
    np.savez(tmp_path / "bad.npz", **{**z, "box_points": np.full(4, 1.5)})
    with pytest.raises(DetectionsFileError, match="bad.npz: key 'box_points' must hold integer"):
        read_detections_npz(tmp_path / "bad.npz")


def test_npz_errors_name_file_and_key(tmp_path):
    p = tmp_path / "bad.npz"
    np.savez(p, frame=np.array([0, 1]), scores=np.ones(2))
    with pytest.raises(DetectionsFileError, match=r"bad.npz: missing key 'boxes3d'"):
        read_detections_npz(p)
    np.savez(p, frame=np.array([0, 1]), scores=np.ones(3), boxes3d=np.ones((2, 7)))
    with pytest.raises(DetectionsFileError, match=r"key 'scores' has 3 rows, 'frame' has 2"):
        read_detections_npz(p)
    np.savez(p, frame=np.array([0, -1]), scores=np.ones(2), boxes3d=np.ones((2, 7)))
    with pytest.raises(DetectionsFileError, match=r"row 1 key 'frame' is -1"):
        read_detections_npz(p)


def test_npz_cli_tracks_and_writes_results(tmp_path):
    frames = []
    for f in range(6):
        b = np.array(
            [[5.0 + 0.1 * f, 1, 0, 0.8, 0.6, 1.7, 0.0], [8.0, -2 + 0.1 * f, 0, 0.8, 0.6, 1.7, 0.0]]
        )
        frames.append(FrameInput(f, Detections3D(b, np.ones(2))))
    write_detections_npz(tmp_path / "in" / "s1.npz", frames)
    assert (
        track_main(["npz", "--detections", str(tmp_path / "in"), "--out", str(tmp_path / "out")])
        == 0
    )
    rows = (tmp_path / "out" / "jrdb" / "s1.txt").read_text().splitlines()
    ids = {int(r.split()[1]) for r in rows}
    assert len(ids) == 2 and len(rows) >= 8
    assert (tmp_path / "out" / "tracks" / "s1.npz").is_file()


@pytest.mark.data
def test_kitti_cli_on_one_real_sequence(shared_data, tmp_path):
    root = shared_data / "kitti_tracking"
    code = track_main(["kitti", "--root", str(root), "--out", str(tmp_path), "--sequences", "0017"])
    assert code == 0
    lines = (tmp_path / "0017.txt").read_text().splitlines()
    types = {ln.split()[2] for ln in lines}
    # 0017 has no labelled car: kitti_car's whole-track score rule drops its 296 car boxes
    assert "Pedestrian" in types and types <= {"Car", "Pedestrian"}
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["totals"]["Car"]["detections"] == 296 and summary["rejected_classes"] == []
    ped = [ln.split() for ln in lines if ln.split()[2] == "Pedestrian"]
    assert min(int(r[1]) for r in ped) > 1_000_000  # class offset keeps ids distinct
    assert len(ped) > 200  # 0017 is the crowded pedestrian sequence


def test_block_detections_save_their_box_point_counts(tmp_path):
    """The detection block's saved file keeps ``box_points`` (also a file of empty frames only,
    whose empty column is not an integer array) and the replay hands them to the tracker."""
    from tracking.pipeline.detection_block import FrameDetections
    from tracking.pipeline.results import write_detections_npz as write_block

    def frame(n, counts):
        f = np.zeros((n, 2), np.float32)
        b3 = np.tile([5.0, 1, 0, 1, 1, 1, 0], (n, 1))
        b2 = np.tile([1.0, 2, 3, 4], (n, 1))
        return FrameDetections(b2, np.ones(n), f, np.ones(n, bool), b3, f, f, counts)

    write_block(
        tmp_path / "s.npz",
        "s",
        [0, 1],
        [frame(2, np.array([4, 30])), frame(0, np.zeros(0, np.int64))],
    )
    _, back = read_detections_npz(tmp_path / "s.npz")
    assert back[0].dets3d.points.tolist() == [4, 30]
    write_block(tmp_path / "e.npz", "e", [0], [frame(0, np.zeros(0, np.int64))])
    with np.load(tmp_path / "e.npz") as z:
        assert "box_points" in z.files and len(z["box_points"]) == 0
    read_detections_npz(tmp_path / "e.npz")  # no dtype error on the empty column
