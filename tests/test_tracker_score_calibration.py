"""The tracker's own score calibration (``Tracker(..., calibrate_scores=True)``, what the JRDB
builders use): 3D scores become ranks of ``cfg.scores`` before every score rule, the first frames'
raw scores are checked against the fit once, the calibration file reader names what is wrong,
and ``jrdb_bench`` keeps its raw rules' meaning on the benchmark's detector."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from tracking.config import ConfigError, TrackerConfig, load_preset
from tracking.empty_output import no_track_reason
from tracking.scores import ScoreCalibration, calibration_overrides, calibrations_to_yaml
from tracking.tracker import Tracker
from tracking.types import Detections3D, FrameInput

# raw scores 0 .. 10 at levels 0, 0.1, ..., 1: rank c(s) = floor(s) / 10 for s in [0, 10]
TABLE = {"scores.detector": "toy", "scores.quantiles": [float(v) for v in range(11)]}


def people(scores: list[float], frame: int) -> Detections3D:
    """One person per score, 3 m apart along y, standing still at x = 6 m."""
    n = len(scores)
    boxes = np.zeros((n, 7))
    boxes[:, 0], boxes[:, 1] = 6.0, 3.0 * np.arange(n)
    boxes[:, 3:6] = [0.6, 0.6, 1.7]
    return Detections3D(boxes, np.asarray(scores, dtype=np.float64))


def run(cfg: TrackerConfig, scores: list[float], frames: int = 4, **kw) -> Tracker:
    trk = Tracker(cfg, **kw)
    for f in range(frames):
        trk.step(FrameInput(f, people(scores, f)))
    return trk


def test_birth_rule_reads_ranks_when_the_tracker_calibrates():
    cfg = TrackerConfig().override({**TABLE, "lifecycle.birth_min_score": 0.5})
    # ranks 0.6 and 0.4: only the first starts a track; raw, both are >= 0.5
    assert run(cfg, [6.5, 4.5], calibrate_scores=True).stats.births == 1
    assert run(cfg, [6.5, 4.5]).stats.births == 2
    # min_det_score too: rank 0.4 < 0.45 is dropped on input and counted
    low = TrackerConfig().override({**TABLE, "lifecycle.min_det_score": 0.45})
    assert run(low, [6.5, 4.5], calibrate_scores=True).stats.below_min_det_score == 4


def test_reported_track_scores_are_calibrated_ranks():
    cfg = TrackerConfig().override({**TABLE, "lifecycle.n_init": 1})
    trk = Tracker(cfg, calibrate_scores=True)
    out = [trk.step(FrameInput(f, people([7.2], f))) for f in range(3)]
    assert out[-1].scores.tolist() == pytest.approx([0.7])


def test_without_quantiles_calibrate_scores_changes_nothing():
    cfg = TrackerConfig().override({"lifecycle.birth_min_score": 0.5})
    a = run(cfg, [6.5, 0.4], calibrate_scores=True)
    b = run(cfg, [6.5, 0.4])
    assert a.stats == b.stats and a.stats.births == 1


def test_off_scale_raw_scores_warn_once_after_enough_detections(caplog):
    cfg = TrackerConfig().override(TABLE)
    caplog.set_level(logging.WARNING, logger="tracking.scores")
    # 10 detections a frame at raw 50-59, all above the fitted range [0, 10]: the range check
    # of the first 10 (frame 0) finds them, and the tracker warns once
    trk = run(cfg, [50.0 + i for i in range(10)], frames=8, calibrate_scores=True)
    warnings = [r.getMessage() for r in caplog.records if "SCORE SCALE MISMATCH" in r.getMessage()]
    assert len(warnings) == 1 and "the first 10 3D detections, up to frame 0" in warnings[0]
    assert trk.stats.scores_off_scale == 1
    caplog.clear()
    # one in ten above the range: too few outside for the range check of the first 10 (10% of
    # them, not most), over the 2% the full check allows once there are 50 (frame 4)
    some = run(cfg, [0.5 + i for i in range(9)] + [50.0], frames=8, calibrate_scores=True)
    warnings = [r.getMessage() for r in caplog.records if "SCORE SCALE MISMATCH" in r.getMessage()]
    assert len(warnings) == 1 and "the first 50 3D detections, up to frame 4" in warnings[0]
    assert some.stats.scores_off_scale == 1
    caplog.clear()
    # a short sequence: 3 frames of 4 detections off the scale are checked (12 >= 10) ...
    short = run(cfg, [50.0, 51.0, 52.0, 53.0], frames=3, calibrate_scores=True)
    assert short.stats.scores_off_scale == 1
    # ... 2 frames (8 detections) are too few to judge
    caplog.clear()
    assert (
        run(cfg, [50.0, 51.0, 52.0, 53.0], frames=2, calibrate_scores=True).stats.scores_off_scale
        == 0
    )
    assert not [r for r in caplog.records if "SCORE SCALE MISMATCH" in r.getMessage()]
    # in range, with one box in ten a hair past its top (10.05: within 1% of the range's width;
    # without that tolerance 10% of the scores would lie outside, over the 2% the check allows)
    ok = run(cfg, [0.5 + i for i in range(9)] + [10.05], frames=8, calibrate_scores=True)
    assert ok.stats.scores_off_scale == 0
    assert not [r for r in caplog.records if "SCORE SCALE MISMATCH" in r.getMessage()]


def test_calibration_file_gives_the_overrides_and_names_what_is_wrong(tmp_path):
    cal = ScoreCalibration("yolo_b", np.array([0.1, 0.2, 0.5, 0.9]))
    good = tmp_path / "scores.yaml"
    good.write_text(calibrations_to_yaml({"Pedestrian": cal}))
    assert calibration_overrides(good) == {
        "scores.detector": "yolo_b",
        "scores.quantiles": [0.1, 0.2, 0.5, 0.9],
    }
    cars = tmp_path / "cars.yaml"
    cars.write_text(calibrations_to_yaml({"Car": cal}))
    with pytest.raises(
        ConfigError, match=r"cars.yaml: no score calibration for class\(es\) \['Pedestrian'\]"
    ):
        calibration_overrides(cars)
    bad = tmp_path / "bad.yaml"
    bad.write_text("Pedestrian: {detector: x, quantiles: [0.5, 0.2]}\n")
    with pytest.raises(ConfigError, match=r"bad.yaml:Pedestrian: scores.quantiles must be"):
        calibration_overrides(bad)
    with pytest.raises(ConfigError, match=r"missing.yaml: cannot read"):
        calibration_overrides(tmp_path / "missing.yaml")


def test_silent_sequence_line_says_the_rules_are_ranks_of_the_named_detector():
    cfg = TrackerConfig().override({**TABLE, "lifecycle.birth_min_score": 0.9})
    trk = run(cfg, [3.0, 4.0], calibrate_scores=True)
    line = no_track_reason("seq-0", trk.stats, cfg, 0)
    assert line is not None and line.endswith(
        "The score rules are calibrated ranks of detector 'toy'; for another detector fit its "
        "own (jrmot-track npz --fit-scores) and pass it with --scores"
    )


def test_jrdb_bench_rules_are_ranks_of_its_table_at_the_raw_thresholds_they_replace():
    """jrdb_bench's birth rule 0.4 is the rank of raw 0.5 on its table (run5 seed 0's YOLO on
    val), and its lowest knot is the detection block's 0.1 threshold, so min_det_score 0.0
    keeps every detection it passes."""
    cfg = load_preset("jrdb_bench")
    cal = ScoreCalibration.from_config(cfg.scores)
    assert cal is not None and cfg.scores.detector == "bench_yolo_run5_seed0"
    assert cal.levels == 100 and 0.1 <= cal.quantiles[0] < 0.1001
    assert cal(np.array([0.5]))[0] == cfg.lifecycle.birth_min_score == 0.4
    assert cfg.lifecycle.min_det_score == 0.0
