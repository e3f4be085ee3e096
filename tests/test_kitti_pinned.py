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
PINNED_2D = {
    "car": {"HOTA": 77.60, "MOTA": 81.56, "IDSW": 30},
    "pedestrian": {"HOTA": 47.97, "MOTA": 50.53, "IDSW": 9},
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
