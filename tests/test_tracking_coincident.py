"""lifecycle.merge_within_m: confirmed tracks on one person (tracking/coincident.py)."""

from __future__ import annotations

import numpy as np
import pytest

from tracking.coincident import coincident
from tracking.config import ConfigError, load_preset
from tracking.tracker import Tracker
from tracking.types import Detections3D, FrameInput


def _coincident_loop(xy, ids, min_m):
    """The obvious slow version: tracks in id order, each against every track kept so far."""
    kept: list[int] = []
    dup = [False] * len(xy)
    for i in sorted(range(len(xy)), key=lambda k: ids[k]):
        if any(np.hypot(*(xy[i] - xy[j])) < min_m for j in kept):
            dup[i] = True
        else:
            kept.append(i)
    return np.array(dup)


def test_coincident_keeps_the_lowest_id_and_judges_against_kept_tracks_only():
    # ids 5, 3, 9 at x 0, 0.15, 0.30: 3 is kept first, and both others lie within 0.2 m of it
    xy = np.array([[0.0, 0.0], [0.15, 0.0], [0.30, 0.0]])
    assert coincident(xy, np.array([5, 3, 9]), 0.2).tolist() == [True, False, True]
    # ids 1, 2, 3 along the same line: 2 is a duplicate of 1; 3 is 0.15 m from 2, but 2 is gone,
    # and 0.30 m from 1, so 3 stays
    assert coincident(xy, np.array([1, 2, 3]), 0.2).tolist() == [False, True, False]
    # closer than, not at: 0.2 m apart is two people
    two = np.array([[0.0, 0.0], [0.2, 0.0]])
    assert coincident(two, np.array([1, 2]), 0.2).tolist() == [False, False]
    assert coincident(np.zeros((0, 2)), np.zeros(0, np.int64), 0.2).shape == (0,)
    assert coincident(np.zeros((1, 2)), np.array([4]), 0.2).tolist() == [False]


def test_coincident_matches_the_loop_on_a_crowd():
    rng = np.random.default_rng(3)
    for _ in range(20):
        n = int(rng.integers(2, 40))
        xy = rng.uniform(0, 3, (n, 2))
        ids = rng.permutation(1000)[:n]
        for m in (0.1, 0.2, 0.5):
            np.testing.assert_array_equal(coincident(xy, ids, m), _coincident_loop(xy, ids, m))


def _two_on_one(f: int) -> FrameInput:
    """Two detections 0.1 m apart on one walker (1 m/s along x, 15 fps) in every frame: both
    are born together in frame 0, so two tracks follow the one person."""
    x = 3.0 + f / 15
    b = np.array([[x, 1.0, 0.0, 0.6, 0.5, 1.7, 0.0], [x + 0.1, 1.0, 0.0, 0.6, 0.5, 1.7, 0.0]])
    return FrameInput(f, Detections3D(b, np.ones(2)))


def _jrdb(**over):
    # hit_min_prob as jrdb_bench: two tracks that split one person's probability still hit
    return load_preset("jrdb").override(
        {
            "association.use_appearance": False,
            "kalman.frame_period_s": 1 / 15,
            "lifecycle.hit_min_prob": 0.5,
            **over,
        }
    )


def test_tracker_deletes_the_younger_of_two_tracks_on_one_person():
    plain = Tracker(_jrdb())
    sets = [plain.step(_two_on_one(f)) for f in range(8)]
    assert sets[-1].ids.tolist() == [1, 2]  # off by default: both reported
    trk = Tracker(_jrdb(**{"lifecycle.merge_within_m": 0.2}))
    sets = [trk.step(_two_on_one(f)) for f in range(8)]
    n_init = trk.cfg.lifecycle.n_init
    assert [len(s.ids) for s in sets[n_init - 1 :]] == [1] * (8 - n_init + 1)
    assert all(s.ids.tolist() == [1] for s in sets[n_init - 1 :])
    assert trk.stats.duplicates_deleted == 1
    # the survivor takes both detections from then on: no new track is born beside it
    assert trk.stats.births == 2


def test_a_deleted_duplicate_is_not_kept_for_reidentification():
    over = {
        "lifecycle.merge_within_m": 0.2,
        "lifecycle.reid_window_s": 5.0,
        "association.use_appearance": True,
        "association.cost": "sum",
        "association.appearance_offset": 1.0,
        "association.appearance_temperature": 0.2,
    }
    trk = Tracker(_jrdb(**over))
    feat = np.eye(4)[:2]
    for f in range(6):
        fr = _two_on_one(f)
        fr.dets3d.features = feat
        trk.step(fr)
    assert trk.stats.duplicates_deleted == 1
    assert len(trk._lost) == 0  # the duplicate left no ended track behind


def test_merge_within_m_must_be_a_positive_number_or_none():
    for bad in (0, -0.2, float("nan"), "near"):
        with pytest.raises(ConfigError, match=r"lifecycle.merge_within_m: .* must be a number > 0"):
            load_preset("jrdb").override({"lifecycle.merge_within_m": bad})
    assert (
        load_preset("jrdb").override({"lifecycle.merge_within_m": None}).lifecycle.merge_within_m
        is None
    )


def test_tracker2d_rejects_merge_within_m():
    from tracking.tracker2d import Tracker2D

    with pytest.raises(ConfigError, match="lifecycle.merge_within_m=0.2"):
        Tracker2D(load_preset("kitti_2d").override({"lifecycle.merge_within_m": 0.2}))
