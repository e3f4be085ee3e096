"""Score calibration (tracking/scores.py): quantile fit, rank mapping, its invariance under a
monotone change of score scale, the off-scale warning, and the preset / YAML round trips."""

from __future__ import annotations

import logging

import numpy as np
import pytest
import yaml

from tracking.config import ConfigError, TrackerConfig, load_preset
from tracking.scores import (
    ScoreCalibration,
    calibrations_to_yaml,
    fit_calibrations,
    fit_quantiles,
)


def test_fit_quantiles_are_order_statistics_of_the_scores():
    s = np.array([5.0, 1.0, 3.0, 2.0, 4.0])
    # levels 0, 1/4, ..., 1 over 5 samples: inverted CDF picks ceil(5 q)-th smallest
    assert fit_quantiles(s, levels=4).tolist() == [1.0, 2.0, 3.0, 4.0, 5.0]
    assert fit_quantiles(s, levels=2).tolist() == [1.0, 3.0, 5.0]
    assert set(fit_quantiles(np.random.default_rng(0).normal(size=37), 10)) <= set(
        np.random.default_rng(0).normal(size=37)
    )


def test_calibrated_score_is_the_fraction_of_knots_reached():
    cal = ScoreCalibration("toy", np.array([0.0, 1.0, 2.0, 3.0, 4.0]))
    raw = np.array([-5.0, 0.0, 0.99, 1.0, 2.5, 4.0, 9.0])
    # c(s) = #{j >= 1: q_j <= s} / 4
    assert cal(raw).tolist() == [0.0, 0.0, 0.0, 0.25, 0.5, 1.0, 1.0]
    assert cal(np.array([[1.0, 3.0]])).shape == (1, 2)


def test_calibration_matches_a_slow_count():
    rng = np.random.default_rng(1)
    fit = rng.gamma(2.0, 2.0, size=500) - 1.0
    cal = ScoreCalibration.fit(fit, "gamma", levels=20)
    raw = np.concatenate([rng.gamma(2.0, 2.0, size=300) - 1.0, cal.quantiles])
    slow = [sum(q <= s for q in cal.quantiles[1:]) / 20 for s in raw]
    assert cal(raw).tolist() == slow


def test_rank_calibration_is_invariant_to_a_monotone_rescale():
    """Fitted on g(scores), the calibration maps g(s) to exactly what the original maps s to."""
    rng = np.random.default_rng(2)
    raw = np.round(rng.normal(3.0, 4.0, size=2000), 4)

    def g(s):
        return 1.0 / (1.0 + np.exp(-(s - 1.0) / 1.5))

    a = ScoreCalibration.fit(raw, "logits")
    b = ScoreCalibration.fit(g(raw), "probabilities")
    assert np.array_equal(a(raw), b(g(raw)))
    new = np.round(rng.normal(3.0, 4.0, size=500), 4)
    assert np.array_equal(a(new), b(g(new)))


def test_off_scale_scores_warn_once_with_the_numbers(caplog):
    rng = np.random.default_rng(3)
    logits = rng.normal(4.0, 4.0, size=3000)
    cal = ScoreCalibration.fit(logits, "pointrcnn")
    cal.where = "Car preset"
    assert cal.off_scale(rng.normal(4.0, 4.0, size=400)) is None  # the same detector
    probs = rng.uniform(0.0, 1.0, size=400)  # inside the logit range, but a narrow band of it
    why = cal.off_scale(probs)
    assert why is not None and "cover only" in why and "'pointrcnn'" in why
    assert "outside its fitted range" in cal.off_scale(logits + 100.0)
    # under 50 scores only the range is judged, and only most of them outside it counts
    assert cal.off_scale(probs[:10]) is None  # a narrow band is noise on 10 boxes
    few = np.concatenate([rng.normal(4.0, 4.0, size=6), logits[:4] + 100.0])
    assert cal.off_scale(few) is None  # 4 of 10 outside
    assert "100.0% of them lie outside" in cal.off_scale(logits[:10] + 100.0)
    assert cal.off_scale(logits[:9] + 100.0) is None  # too few detections to judge
    with caplog.at_level(logging.WARNING, logger="tracking.scores"):
        assert cal.check(probs, "Car 0000")
        assert cal.check(probs, "Car 0001")
    warnings = [r for r in caplog.records if "SCORE SCALE MISMATCH" in r.getMessage()]
    assert len(warnings) == 1
    assert "Car 0000" in warnings[0].getMessage() and "--fit-scores" in warnings[0].getMessage()


def test_bad_quantile_tables_are_rejected():
    with pytest.raises(ConfigError, match="non-decreasing"):
        ScoreCalibration("x", np.array([0.0, 2.0, 1.0]), "Car preset")
    with pytest.raises(ConfigError, match="at least 2"):
        ScoreCalibration("x", np.array([0.0]))
    with pytest.raises(ValueError, match="not finite"):
        fit_quantiles(np.array([0.0, np.nan]))
    with pytest.raises(ValueError, match="zero detections"):
        fit_quantiles(np.zeros(0))


def test_yaml_table_round_trips_exactly_into_a_config():
    rng = np.random.default_rng(4)
    cals = fit_calibrations({"Car": [rng.normal(size=100), rng.normal(size=50)]}, "toy", 10)
    data = yaml.safe_load(calibrations_to_yaml(cals))
    cfg = TrackerConfig.from_dict({"scores": data["Car"]})
    back = ScoreCalibration.from_config(cfg.scores)
    assert back is not None and back.detector == "toy"
    assert np.array_equal(back.quantiles, cals["Car"].quantiles)
    assert ScoreCalibration.from_config(TrackerConfig().scores) is None  # no table: raw scores


@pytest.mark.parametrize(
    "name", ["kitti_car", "kitti_pedestrian", "kitti_car_3d", "kitti_pedestrian_3d"]
)
def test_kitti_presets_name_their_detector_and_keep_rules_in_calibrated_units(name):
    cfg = load_preset(name)
    cal = ScoreCalibration.from_config(cfg.scores, name)
    assert cal is not None and cal.detector == "pointrcnn" and cal.levels == 100
    for rule in (cfg.lifecycle.birth_min_score, cfg.output.min_mean_score):
        assert rule == float("-inf") or 0.0 <= rule <= 1.0


def _objs(frame, ids, score):
    from tracking.io.kitti.labels import KittiObjects

    n = len(frame)
    return KittiObjects(
        frame=np.asarray(frame, np.int64),
        track_id=np.asarray(ids, np.int64),
        type=np.full(n, "Car", dtype="<U16"),
        truncated=np.zeros(n),
        occluded=np.zeros(n, dtype=np.int64),
        alpha=np.zeros(n),
        boxes2d=np.tile([0.0, 0.0, 10.0, 10.0], (n, 1)),
        hwl_xyz_ry=np.tile([1.5, 1.6, 4.0, 0.0, 1.0, 10.0, 0.0], (n, 1)),
        score=np.asarray(score, np.float64),
    )


def test_track_level_filter_uses_each_tracks_latest_running_score():
    from tracking.config import OutputConfig
    from tracking.runners.kitti import track_level_filter

    # rows out of frame order; track 7's latest box (frame 3) carries 0.2, track 9's 0.8
    objs = _objs([2, 0, 3, 1, 0, 1], [7, 7, 7, 9, 9, 7], [0.5, 0.9, 0.2, 0.8, 0.6, 0.7])
    same = track_level_filter(objs, OutputConfig())
    assert same is objs  # defaults: nothing to do
    final = track_level_filter(objs, OutputConfig(track_score="final"))
    assert final.score.tolist() == [0.2, 0.2, 0.2, 0.8, 0.8, 0.2]
    assert final.frame.tolist() == objs.frame.tolist()
    kept = track_level_filter(objs, OutputConfig(min_track_score=0.5))
    assert kept.track_id.tolist() == [9, 9] and kept.score.tolist() == [0.8, 0.6]
    short = track_level_filter(objs, OutputConfig(min_track_boxes=3))
    assert set(short.track_id.tolist()) == {7} and len(short.frame) == 4
    with pytest.raises(ConfigError, match="track_score"):
        TrackerConfig.from_dict({"output": {"track_score": "max"}})
