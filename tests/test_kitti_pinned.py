"""The KITTI train-split figures the README quotes, pinned: tracker (its shipped presets) plus
evaluator, end to end. A refactor of either that moves a number fails here."""

from __future__ import annotations

import json

import pytest

from jrmot_train.track import main as track_main
from tracking.evaluation.cli import main as eval_main

# README "Tracking on KITTI", KITTI 2D mode (= trackeval 1.3.0), PointRCNN 3D + RRC 2D.
# Score rules are calibrated ranks of PointRCNN's scores (tracking/scores.py, the presets'
# `scores:` tables): birth and mean-score rules on ranks, track scores means of ranks.
# Offline whole-track filters (output.min_track_score) and pedestrian gates of 0.8 since the
# re-tune against trackeval (Car 77.60 / 81.56, Pedestrian 47.97 / 50.53 before).
PINNED_2D = {
    "car": {"HOTA": 78.64, "MOTA": 83.97, "IDSW": 23},
    "pedestrian": {"HOTA": 54.33, "MOTA": 63.09, "IDSW": 7},
}
# README, AB3DMOT's 3D protocol (kitti3d = AB3DMOT's evaluate.py, 3D IoU 0.25), presets
# kitti_<class>_3d (gate 0.8, every box scored with its track's final mean calibrated score)
PINNED_3D = {
    "car": {"sAMOTA": 91.29, "MOTA": 85.28, "IDS": 0, "FP": 518, "FN": 1791},
    "pedestrian": {"sAMOTA": 70.02, "MOTA": 65.05, "IDS": 0, "FP": 35, "FN": 427},
}


@pytest.mark.data
def test_kitti_train_split_hota_is_pinned(shared_data, tmp_path):
    root = shared_data / "kitti_tracking"
    assert track_main(["kitti", "--root", str(root), "--out", str(tmp_path / "res")]) == 0
    out = tmp_path / "m.json"
    code = eval_main(
        [
            "--mode", "kitti2d",
            "--gt-dir", str(root),
            "--results", str(tmp_path / "res"),
            "--classes", "car", "pedestrian",
            "--out", str(out),
        ]
    )  # fmt: skip
    assert code == 0
    got = json.loads(out.read_text())
    for cls, want in PINNED_2D.items():
        m = got[cls]
        for k, v in want.items():
            assert round(m[k], 2) == pytest.approx(v, abs=1e-9), (cls, k, m[k])


@pytest.mark.data
def test_kitti_train_split_3d_protocol_is_pinned(shared_data, tmp_path):
    root = shared_data / "kitti_tracking"
    res = tmp_path / "res"
    assert track_main(["kitti", "--root", str(root), "--out", str(res), "--protocol", "3d"]) == 0
    summary = json.loads((res / "summary.json").read_text())
    assert summary["empty_classes"] == [] and summary["totals"]["Pedestrian"]["boxes"] > 0
    out = tmp_path / "m.json"
    args = ["--mode", "kitti3d", "--gt-dir", str(root), "--results", str(res), "--out", str(out)]
    assert eval_main([*args, "--classes", "car", "pedestrian"]) == 0
    got = json.loads(out.read_text())
    for cls, want in PINNED_3D.items():
        m = got[cls]
        for k, v in want.items():
            assert round(m[k], 2) == pytest.approx(v, abs=1e-9), (cls, k, m[k])
