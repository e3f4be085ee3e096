"""Crowd simulation of the sample set: identities, plausible motion, entering/leaving, determinism."""

from __future__ import annotations

import numpy as np

from datamodules.sample.config import SampleSetConfig
from datamodules.sample.motion import BODY_RADIUS, _obstacle_vectors, simulate_crowd
from datamodules.sample.scene import sample_scene
from datamodules.sample.sequence import sequence_rng

CFG = SampleSetConfig(frames=240, spawn_rate=1.0, walkers=(6, 8), groups=(1, 1), standing=(1, 1))


def _sim(seed: int, cfg: SampleSetConfig = CFG):
    rng = sequence_rng(seed, 0)
    scene = sample_scene(rng, cfg)
    return scene, simulate_crowd(rng, cfg, scene)


def test_people_move_plausibly_and_keep_their_identity():
    scene, crowd = _sim(3)
    dt = 1.0 / CFG.fps
    prev = None
    for state in crowd.frames:
        assert len(np.unique(state.ids)) == len(state.ids)
        assert np.isfinite(state.xy).all()
        # inside the room, out of the furniture, apart from each other
        assert (np.abs(state.xy[:, 0]) <= scene.room.half_x).all()
        assert (np.abs(state.xy[:, 1]) <= scene.room.half_y).all()
        if len(scene.static):
            assert (_obstacle_vectors(scene, state.xy)[0] > 0.0).all()
        d = np.hypot(*(state.xy[:, None] - state.xy[None]).transpose(2, 0, 1))
        assert (d[~np.eye(len(d), dtype=bool)] > 0.5 * BODY_RADIUS).all()
        if prev is not None:
            common, a, b = np.intersect1d(prev.ids, state.ids, return_indices=True)
            step = np.hypot(*(state.xy[b] - prev.xy[a]).T)
            assert (step <= 2.5 * dt).all(), "nobody teleports or runs faster than 2.5 m/s"
        prev = state
    ids_per_frame = [set(s.ids.tolist()) for s in crowd.frames]
    entered = set.union(*ids_per_frame) - ids_per_frame[0]
    left = ids_per_frame[0] - ids_per_frame[-1]
    assert entered and left, "people enter and leave during 16 s"
    speeds = np.concatenate([s.speed for s in crowd.frames])
    assert (speeds > 0.6).mean() > 0.3 and (speeds < 0.1).mean() > 0.05, "walkers and standers"
    looks = crowd.looks
    heights = np.array([lk.height for lk in looks.values()])
    assert ((heights >= 1.5) & (heights <= 1.95)).all()
    shirts = np.array([lk.shirt for lk in looks.values()])
    assert len(np.unique(shirts.round(3), axis=0)) == len(shirts), "distinct clothes"


def test_same_seed_same_crowd_other_seed_other_crowd():
    cfg = SampleSetConfig(frames=30)
    _, a = _sim(5, cfg)
    _, b = _sim(5, cfg)
    _, c = _sim(6, cfg)
    for fa, fb in zip(a.frames, b.frames, strict=True):
        np.testing.assert_array_equal(fa.ids, fb.ids)
        np.testing.assert_array_equal(fa.xy, fb.xy)
    assert not np.array_equal(a.frames[0].xy[:2], c.frames[0].xy[:2])


def test_ego_motion_moves_the_robot_only_when_asked():
    _, still = _sim(2, SampleSetConfig(frames=45))
    _, moving = _sim(2, SampleSetConfig(frames=45, ego_motion=True))
    assert np.ptp(still.robot[:, :2], axis=0).max() == 0.0
    travelled = np.hypot(*np.diff(moving.robot[:, :2], axis=0).T).sum()
    assert 0.3 < travelled < 0.4 * 3.0 + 1e-6
