"""A sequence with 3D detections and no reported track is named, with the rules that silenced it
(``tracking.empty_output``), instead of an empty result file and exit 0."""

from __future__ import annotations

import numpy as np

from tracking.config import TrackerConfig
from tracking.empty_output import no_track_reason
from tracking.tracker import Tracker
from tracking.types import Detections3D, FrameInput


def _walk(scores: list[float]) -> list[FrameInput]:
    """One person walking along x, one detection per frame with the given score."""
    return [
        FrameInput(
            f, Detections3D(np.array([[5.0 + 0.1 * f, 1, 0, 0.8, 0.6, 1.7, 0.0]]), np.array([s]))
        )  # fmt: skip
        for f, s in enumerate(scores)
    ]


def _track(cfg: TrackerConfig, frames: list[FrameInput]) -> tuple[Tracker, int]:
    tracker = Tracker(cfg)
    return tracker, sum(len(tracker.step(fr).ids) for fr in frames)


def test_the_counters_say_which_rule_removed_the_detections():
    cfg = TrackerConfig().override(
        {"lifecycle.min_det_score": 0.2, "lifecycle.birth_min_score": 0.5}
    )
    tracker, reported = _track(cfg, _walk([0.1, 0.3, 0.3, 0.1, 0.3, 0.3]))
    s = tracker.stats
    assert reported == 0 and s.births == 0
    assert (s.rows_3d, s.below_min_det_score, s.births_below_score) == (6, 2, 4)
    assert no_track_reason("seq-7", s, cfg, reported) == (
        "seq-7: no track reported from 6 3D detections in 6 frames: 2 scored under "
        "lifecycle.min_det_score=0.2, 4 outside every track scored under "
        "lifecycle.birth_min_score=0.5; 0 tracks started, none reported (lifecycle.n_init=2, "
        "output.min_mean_score=-inf). Score rules in one detector's raw units may not fit this "
        "detector's scores"
    )


def test_a_detection_inside_a_gate_is_not_counted_as_a_refused_birth():
    cfg = TrackerConfig().override({"lifecycle.birth_min_score": 0.5})
    # the first frame starts a track; the low-scored rest fall in its gate
    tracker, _ = _track(cfg, _walk([0.9, 0.3, 0.3, 0.3]))
    assert tracker.stats.births == 1 and tracker.stats.births_below_score == 0


def test_no_reason_when_a_track_was_reported_or_nothing_was_detected():
    cfg = TrackerConfig().override({"lifecycle.birth_min_score": 0.5})
    tracker, reported = _track(cfg, _walk([0.9] * 6))
    assert reported > 0 and no_track_reason("s", tracker.stats, cfg, reported) is None
    tracker, reported = _track(cfg, [FrameInput(f, Detections3D()) for f in range(4)])
    assert tracker.stats.rows_3d == 0 and no_track_reason("s", tracker.stats, cfg, 0) is None


def test_tentative_tracks_that_never_confirm_are_named_too():
    cfg = TrackerConfig().override({"lifecycle.n_init": 5})
    tracker, reported = _track(cfg, _walk([0.9] * 3))
    reason = no_track_reason("s", tracker.stats, cfg, reported)
    assert reported == 0 and reason is not None
    assert "1 tracks started, none reported (lifecycle.n_init=5" in reason
