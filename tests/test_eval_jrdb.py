"""JRDB 3D protocol and result files, the per-distance breakdown, and the jrmot-eval CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tracking.evaluation import SequenceData
from tracking.evaluation.cli import main
from tracking.evaluation.distance import distance_breakdown, plot_distance_breakdown
from tracking.evaluation.jrdb import JrdbRules, evaluate_jrdb, evaluate_jrdb_tracks
from tracking.evaluation.kitti import ResultFileError
from tracking.io.jrdb.results import (
    JRDBTracks,
    read_jrdb_tracking_file,
    write_jrdb_tracking_file,
)

PERSON = (0.6, 0.5, 1.7)  # l, w, h in metres


def _people(xs: list[float], frames: int = 4, id_offset: int = 0, dx: float = 0.0) -> JRDBTracks:
    """People standing at (x, 1 m) in the base frame, one track each, over ``frames`` frames."""
    f, ids, boxes = [], [], []
    for t in range(frames):
        for k, x in enumerate(xs):
            f.append(t)
            ids.append(k + id_offset)
            boxes.append([x + dx, 1.0, 0.0, *PERSON, 0.0])
    return JRDBTracks.from_arrays(f, ids, boxes, np.full(len(f), 0.9))


def test_result_file_round_trip(tmp_path: Path):
    tracks = _people([2.0, 7.5], frames=2, id_offset=3)
    write_jrdb_tracking_file(tmp_path / "0000.txt", tracks)
    back = read_jrdb_tracking_file(tmp_path / "0000.txt")
    np.testing.assert_allclose(back.boxes, tracks.boxes, atol=1e-6)
    np.testing.assert_array_equal(back.track_id, tracks.track_id)
    np.testing.assert_allclose(back.score, 0.9)
    assert list(back.lines) == [1, 2, 3, 4]
    # the KITTI-like columns: h w l, then x = -y_base, y = -z_base + h/2, z = x_base
    first = (tmp_path / "0000.txt").read_text().splitlines()[0].split()
    assert first[2] == "Pedestrian" and first[6:10] == ["-1"] * 4
    np.testing.assert_allclose([float(v) for v in first[10:16]], [1.7, 0.5, 0.6, -1.0, 0.85, 2.0])


def test_jrdb_protocol_distance_limit_and_threshold():
    gt = _people([2.0, 7.0, 30.0])  # the person at 30 m is beyond the 25 m limit
    # shifted 0.3 m along its 0.6 m length: IoU 0.3/0.9 = 1/3, above JRDB's 0.3, below 0.5
    res = _people([2.0, 7.0, 30.0], id_offset=10, dx=0.3)
    m = evaluate_jrdb_tracks({"s": gt}, {"s": res})["pedestrian"]
    assert (m["GT_Dets"], m["Dets"]) == (8, 8)
    assert (m["CLR_TP"], m["CLR_FP"], m["CLR_FN"]) == (8, 0, 0)
    assert m["MOTP"] == pytest.approx(100.0 / 3.0)
    assert m["IDTP"] == 0  # identity keeps its 0.5 threshold
    strict = evaluate_jrdb_tracks({"s": gt}, {"s": res}, rules=JrdbRules(clear_threshold=0.5))
    assert strict["pedestrian"]["CLR_TP"] == 0


def test_jrdb_vertical_union_switch_changes_the_similarity():
    gt = _people([3.0])
    lifted = JRDBTracks.from_arrays(gt.frame, gt.track_id + 5, gt.boxes + [0, 0, 0.85, 0, 0, 0, 0])
    plain = evaluate_jrdb_tracks({"s": gt}, {"s": lifted})
    quirk = evaluate_jrdb_tracks({"s": gt}, {"s": lifted}, rules=JrdbRules(vertical_union=True))
    # half the height overlaps: true IoU 0.85 / 2.55 = 1/3; the toolkit's "IoU" is 2.55 / 0.85 = 3
    assert plain["pedestrian"]["MOTP"] == pytest.approx(100.0 / 3.0)
    assert quirk["pedestrian"]["MOTP"] == pytest.approx(300.0)


def test_jrdb_files_and_bad_rows(tmp_path: Path):
    write_jrdb_tracking_file(
        tmp_path / "gt" / "label_02" / "0000.txt", _people([2.0]), with_score=False
    )
    write_jrdb_tracking_file(tmp_path / "res" / "0000.txt", _people([2.0], id_offset=4))
    m = evaluate_jrdb(tmp_path / "gt", tmp_path / "res")["pedestrian"]
    assert (m["CLR_TP"], m["IDSW"], m["MOTA"]) == (4, 0, 100.0)
    text = (tmp_path / "res" / "0000.txt").read_text().splitlines()
    (tmp_path / "res" / "0000.txt").write_text("\n".join([*text, text[-1]]) + "\n")
    with pytest.raises(ResultFileError, match=r"res/0000.txt:line 5: field 'track_id'"):
        evaluate_jrdb(tmp_path / "gt", tmp_path / "res")


def _ranged_sequence() -> SequenceData:
    """Gt at 3 m (matched, then switches id), 12 m (missed), and a tracker FP at 22 m."""
    gts, trks, sims = [], [], []
    for t in range(4):
        gts.append(np.array([1, 2]))
        trks.append(np.array([10 if t < 2 else 11, 50]))
        sims.append(np.array([[0.9, 0.0], [0.0, 0.0]]))
    return SequenceData(
        gts,
        trks,
        sims,
        name="ranged",
        gt_distance=[np.array([3.0, 12.0])] * 4,
        tracker_distance=[np.array([3.1, 22.0])] * 4,
    )


def test_distance_breakdown_counts_by_range(tmp_path: Path):
    rows = {r["range"]: r for r in distance_breakdown([_ranged_sequence()])}
    assert list(rows) == ["0-5", "5-10", "10-15", "15-20", "20-25"]
    near = rows["0-5"]
    assert (near["CLR_TP"], near["IDSW"], near["CLR_FP"], near["GT_Dets"]) == (4, 1, 0, 4)
    assert near["MOTA"] == pytest.approx(75.0) and near["MOTP"] == pytest.approx(90.0)
    assert (rows["10-15"]["CLR_FN"], rows["10-15"]["MOTA"]) == (4, 0.0)
    assert rows["20-25"]["CLR_FP"] == 4 and rows["20-25"]["MOTA"] is None  # no gt there
    assert rows["5-10"]["MOTP"] is None
    png = plot_distance_breakdown(list(rows.values()), tmp_path / "d.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_jrdb_writes_json_and_plot(tmp_path: Path, capsys):
    write_jrdb_tracking_file(tmp_path / "gt" / "0000.txt", _people([2.0, 8.0]), with_score=False)
    write_jrdb_tracking_file(tmp_path / "res" / "0000.txt", _people([2.0], id_offset=4))
    out = tmp_path / "m.json"
    code = main(
        ["--mode", "jrdb3d", "--gt-dir", str(tmp_path / "gt"), "--results", str(tmp_path / "res"),
         "--out", str(out), "--by-distance", "--distance-plot", str(tmp_path / "d.png")]
    )  # fmt: skip
    assert code == 0
    metrics = json.loads(out.read_text())
    assert metrics["pedestrian"]["CLR_TP"] == 4 and metrics["pedestrian"]["CLR_FN"] == 4
    assert metrics["pedestrian"]["MOTA"] == pytest.approx(50.0)
    assert metrics["pedestrian"]["by_distance"][1]["CLR_FN"] == 4  # the person at 8 m
    assert (tmp_path / "d.png").is_file()
    assert "HOTA" in capsys.readouterr().out


def test_cli_reports_bad_input_without_a_traceback(tmp_path: Path, capsys):
    write_jrdb_tracking_file(tmp_path / "gt" / "0000.txt", _people([2.0]), with_score=False)
    code = main(
        ["--mode", "jrdb3d", "--gt-dir", str(tmp_path / "gt"), "--results", str(tmp_path / "res")]
    )
    assert code == 2
    assert "results folder not found: " in capsys.readouterr().err


def test_jrdb_json_labels_as_ground_truth(tmp_path: Path):
    from tracking.io.jrdb.labels import JRDBBoxes3D, write_labels_3d

    people = _people([2.0, 9.0], frames=3)
    frames = {}
    for t in range(3):
        rows = people.frame == t
        n = int(rows.sum())
        frames[t] = JRDBBoxes3D(
            np.array([f"pedestrian:{i}" for i in people.track_id[rows]]),
            people.track_id[rows],
            people.boxes[rows],
            np.full(n, 50, np.int64),
            np.full(n, np.nan),
        )
    write_labels_3d(tmp_path / "root" / "labels" / "labels_3d" / "cafe_0.json", frames)
    # the tracker finds the near person only, under one id
    write_jrdb_tracking_file(tmp_path / "res" / "cafe_0.txt", _people([2.0], frames=3, id_offset=7))
    m = evaluate_jrdb(tmp_path / "root", tmp_path / "res")["pedestrian"]
    assert (m["GT_Dets"], m["CLR_TP"], m["CLR_FN"], m["CLR_FP"], m["IDSW"]) == (6, 3, 3, 0, 0)
    assert (m["MT"], m["ML"]) == (1, 1)
