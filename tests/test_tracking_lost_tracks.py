"""Re-identification of ended tracks: the pool against a brute-force search, and the tracker's
rule end to end (an id kept over a long detector gap; refused for another look, too far, too
late, or with the rule off)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from tracking.config import ConfigError, load_preset
from tracking.lost_tracks import LostTracks, max_feature_distance2
from tracking.tracker import Tracker
from tracking.tracker2d import Tracker2D
from tracking.types import Detections3D, FrameInput


def test_max_feature_distance2_is_where_the_llr_reaches_the_minimum():
    assert max_feature_distance2(1.229, 0.1656, 3.0) == pytest.approx(1.229 - 3 * 0.1656)
    # the LLR -(d2 - offset) / T at that distance is the minimum
    d2 = max_feature_distance2(1.5, 0.2, 2.0)
    assert -(d2 - 1.5) / 0.2 == pytest.approx(2.0)


def pool() -> LostTracks:
    p = LostTracks()
    p.add(
        np.array([7, 8, 9]),
        np.array([[1.0, 0.0], [0.0, 1.0], [np.nan, 0.0]]),  # 9: no feature, never kept
        np.array([[0.0, 0.0], [5.0, 0.0], [9.0, 9.0]]),
        np.array([1.0, 2.0, 2.0]),
    )
    return p


def test_pool_keeps_rows_with_features_and_expires_by_time():
    p = pool()
    assert p.ids.tolist() == [7, 8]
    p.expire(now=4.5, window_s=3.0)  # 7 last matched at 1.0 s: 3.5 s ago
    assert p.ids.tolist() == [8]


def brute_force_claim(p: LostTracks, feat, xy, now, max_d2, radius, speed) -> list[int]:
    """Every one-to-one assignment of new tracks to pool rows (or none), allowed pairs only; the
    one with most pairs, then the least summed distance."""
    n, k = len(feat), len(p)
    best: tuple = (0, 0.0, [-1] * n)
    for choice in itertools.product(range(-1, k), repeat=n):
        used = [c for c in choice if c >= 0]
        if len(used) != len(set(used)):
            continue
        total, ok = 0.0, True
        for i, c in enumerate(choice):
            if c < 0:
                continue
            d2 = float(((feat[i] - p.feat[c]) ** 2).sum())
            reach = radius + speed * (now - p.t[c])
            ok &= d2 <= max_d2 and np.linalg.norm(xy[i] - p.xy[c]) <= reach
            total += d2
        if ok and (len(used) > best[0] or (len(used) == best[0] and total < best[1])):
            best = (len(used), total, [int(p.ids[c]) if c >= 0 else -1 for c in choice])
    return best[2]


@pytest.mark.parametrize("seed", range(20))
def test_claim_equals_a_brute_force_search(seed):
    rng = np.random.default_rng(seed)
    p = LostTracks()
    k = int(rng.integers(1, 4))
    p.add(
        np.arange(10, 10 + k),
        rng.normal(size=(k, 3)),
        rng.uniform(0, 4, (k, 2)),
        rng.uniform(0, 1, k),
    )
    feat = p.feat[rng.integers(0, k, 3)] + rng.normal(0, 0.5, (3, 3))
    xy = rng.uniform(0, 4, (3, 2))
    args = (2.0, 1.5, 0.5, 1.0)
    want = brute_force_claim(p, feat, xy, *args)
    ids_before = p.ids.copy()
    got = p.claim(feat, xy, *args)
    # the same set of re-identified pairs (ties between equal totals aside: none with noise)
    assert got.tolist() == want
    assert sorted(p.ids.tolist()) == sorted(set(ids_before.tolist()) - set(got[got >= 0].tolist()))


def test_claim_refuses_another_look_too_far_and_takes_each_id_once():
    p = pool()
    feat = np.array([[1.0, 0.1], [1.0, 0.0], [0.0, 1.0]])
    xy = np.array([[0.5, 0.0], [0.2, 0.0], [20.0, 0.0]])
    # track 1 and 2 both look like 7; 2 is nearer in feature: it takes 7. Track 3 looks like 8
    # but is 15 m away after 1 s (reach 1 + 2 x 1 = 3 m)
    got = LostTracks.claim(p, feat, xy, now=3.0, max_d2=0.5, radius_m=1.0, max_speed_mps=2.0)
    assert got.tolist() == [-1, 7, -1]
    assert p.ids.tolist() == [8]


# ---------------------------------------------------------------- the tracker's rule
PERSON = np.array([[8.0, 0.0, -0.8, 0.7, 0.6, 1.7, 0.0]])
LOOK = np.array([[1.0, 0.0, 0.0]])
OTHER = np.array([[0.0, 1.0, 0.0]])


def reid_cfg(**over):
    base = {
        "association.cost": "sum",
        "association.appearance_offset": 1.0,
        "association.appearance_temperature": 0.2,
        "lifecycle.reid_window_s": 2.0,
        "lifecycle.reid_min_llr": 3.0,  # d2 <= 1.0 - 3 x 0.2 = 0.4
    }
    return load_preset("kitti").override({**base, **over})  # n_init 2, n_term 2, 10 Hz


def run_gap(cfg, back_feat, gap=10, shift=0.0):
    """A person seen for 5 frames, lost for ``gap`` frames, seen again (moved by ``shift`` m):
    the ids reported before and after the gap."""
    trk = Tracker(cfg)
    before, after = set(), set()
    for f in range(5):
        before |= set(
            trk.step(FrameInput(f, Detections3D(PERSON, np.ones(1), None, LOOK))).ids.tolist()
        )
    for f in range(5, 5 + gap):
        trk.step(FrameInput(f))
    back = PERSON + np.array([[shift, 0, 0, 0, 0, 0, 0]])
    for f in range(5 + gap, 10 + gap):
        after |= set(
            trk.step(FrameInput(f, Detections3D(back, np.ones(1), None, back_feat))).ids.tolist()
        )
    return before, after, trk.stats.reidentified


def test_a_person_lost_longer_than_n_term_keeps_the_id():
    assert run_gap(reid_cfg(), LOOK) == ({1}, {1}, 1)


def test_no_reid_for_another_look_too_far_too_late_or_with_the_rule_off():
    assert run_gap(reid_cfg(), OTHER) == ({1}, {2}, 0)
    # 1 s after the last match the reach is 1 + 2 x 1.1 = 3.2 m
    assert run_gap(reid_cfg(), LOOK, shift=4.0) == ({1}, {2}, 0)
    assert run_gap(reid_cfg(), LOOK, shift=3.0)[1] == {1}
    assert run_gap(reid_cfg(), LOOK, gap=30) == ({1}, {2}, 0)  # 3 s > reid_window_s 2 s
    assert run_gap(reid_cfg(**{"lifecycle.reid_window_s": None}), LOOK) == ({1}, {2}, 0)


def test_reid_is_off_without_appearance_and_refused_without_the_llr_fit():
    for over in ({"association.use_appearance": False}, {"association.cost": "iou"}):
        assert run_gap(reid_cfg(**over), LOOK) == ({1}, {2}, 0)
    with pytest.raises(ConfigError, match="reid_window_s.*association.cost 'sum'"):
        Tracker(reid_cfg(**{"association.cost": "entropy"}))
    with pytest.raises(ConfigError, match="reid_window_s"):
        Tracker2D(reid_cfg())
    with pytest.raises(ConfigError, match="reid_window_s"):
        reid_cfg(**{"lifecycle.reid_window_s": 0})


def test_ids_stay_unique_per_frame_when_people_come_and_go():
    """Six walkers, each seen in a random half of the frames, with two looks between them (so
    many pairs pass the LLR): ids are re-identified, and every frame's reported ids are
    distinct."""
    rng = np.random.default_rng(3)
    looks = np.eye(3)[:2]
    trk = Tracker(reid_cfg(**{"lifecycle.reid_window_s": 1.0}))
    start = rng.uniform(-4, 4, (6, 2))
    for f in range(80):
        seen = rng.random(6) < 0.5
        b = np.tile(PERSON, (6, 1))
        b[:, :2] = start + 0.05 * f
        b[:, 1] += np.arange(6) * 1.5
        k = np.flatnonzero(seen)
        out = trk.step(FrameInput(f, Detections3D(b[k], np.ones(len(k)), None, looks[k % 2])))
        assert len(set(out.ids.tolist())) == len(out)
    assert trk.stats.reidentified > 0
