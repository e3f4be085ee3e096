"""Time in the tracker: the predict step over the frames' timestamps (fixed rate without them),
the gap horizon ``lifecycle.max_gap_s`` and the bound on huge clusters."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from tracking.association import AssociationParams, _marginals_bounded
from tracking.config import ConfigError, TrackerConfig, load_preset
from tracking.jpda import gate_clusters, jpda_marginals
from tracking.lifecycle import FrameClock
from tracking.runners.npz import DetectionsFileError, read_detections_npz, write_detections_npz
from tracking.tracker import Tracker
from tracking.tracker2d import Tracker2D
from tracking.types import Detections2D, Detections3D, FrameInput, TrackerInputError

FPS = 15.0


def _person(xy: tuple[float, float]) -> Detections3D:
    """One pedestrian box at ``xy`` (score 5: above kitti_pedestrian's birth_min_score 2)."""
    return Detections3D(np.array([[xy[0], xy[1], 0.0, 0.6, 0.5, 1.7, 0.0]]), np.array([5.0]))


def _walker_frames(n: int, *, stamp0: float = 100.0) -> list[FrameInput]:
    """One person walking 1 m/s along x from (4, 0), 15 fps, stamped stamp0 + f / 15 s."""
    return [
        FrameInput(f, _person((4.0 + f / FPS, 0.0)), timestamp=stamp0 + f / FPS) for f in range(n)
    ]


# ------------------------------------------------------------------ the clock
def _never(msg: str) -> None:
    raise AssertionError(msg)


def test_clock_fixed_rate_is_the_frame_index_difference():
    c = FrameClock(0.1, None)
    assert c.advance(3, None, _never).dt_s == pytest.approx(0.1)  # the first frame: one period
    t = c.advance(7, None, _never)
    assert (t.dt_s, t.periods, t.gap, t.timed_by) == (0.1 * 4, 4, False, "frame_rate")


def test_clock_uses_timestamps_and_flags_a_gap_beyond_the_horizon():
    c = FrameClock(0.1, 1.0)
    c.advance(0, 50.0, _never)
    t = c.advance(1, 50.25, _never)  # one frame index, a quarter of a second
    assert (t.dt_s, t.periods, t.gap, t.timed_by) == (0.25, 2.5, False, "timestamp")
    assert c.advance(2, 51.25, _never).gap is False  # exactly the horizon: kept
    assert c.advance(3, 52.26, _never).gap is True
    assert c.advance(30, None, _never).gap is True  # 27 frames at the fixed rate: 2.7 s


def test_clock_now_is_the_sum_of_its_steps_and_restarts_on_reset():
    c = FrameClock(0.1, 1.0)
    c.advance(0, 50.0, _never)  # one period
    c.advance(1, 50.25, _never)  # 0.25 s by the stamps
    c.advance(4, None, _never)  # 3 frames at the fixed rate
    assert c.now_s == pytest.approx(0.1 + 0.25 + 0.3)
    c.reset()
    assert c.now_s == 0.0


@pytest.mark.parametrize("bad_stamp", [10.0, 9.0, float("nan"), float("inf")])
def test_clock_reports_a_bad_timestamp_and_falls_back_to_the_rate(bad_stamp):
    c = FrameClock(0.1, 1.0)
    c.advance(0, 10.0, _never)
    seen: list[str] = []
    t = c.advance(1, bad_stamp, seen.append)
    assert len(seen) == 1 and "frame 1" in seen[0] and "timestamp" in seen[0]
    assert (t.dt_s, t.timed_by) == (pytest.approx(0.1), "frame_rate")
    # the next frame has no usable predecessor stamp: the rate again, then the stamps resume
    assert c.advance(2, 3.0, _never).timed_by == "frame_rate"
    assert c.advance(3, 3.1, _never).dt_s == pytest.approx(0.1)


def test_tracker_raises_on_a_non_increasing_timestamp_naming_the_frame():
    trk = Tracker(load_preset("jrdb").override({"on_bad_detection": "raise"}))
    trk.step(FrameInput(0, _person((4, 0)), timestamp=5.0))
    with pytest.raises(TrackerInputError, match=r"frame 1: timestamp 5\.0 s is not after"):
        trk.step(FrameInput(1, _person((4, 0)), timestamp=5.0))


def test_tracker_counts_a_bad_timestamp_in_skip_mode():
    trk = Tracker(load_preset("jrdb"))
    trk.step(FrameInput(0, _person((4, 0)), timestamp=5.0))
    trk.step(FrameInput(1, _person((4, 0)), timestamp=4.0))
    assert trk.stats.bad_timestamps == 1 and trk.num_tracks == 1


# ------------------------------------------------------------------ the predict step
def _states(trk: Tracker | Tracker2D) -> np.ndarray:
    return trk._tracks.x.copy()


def test_timestamps_at_the_frame_rate_predict_as_the_fixed_rate():
    period = load_preset("jrdb").kalman.frame_period_s  # 0.0666667, not exactly 1 / 15
    a, b = Tracker(load_preset("jrdb")), Tracker(load_preset("jrdb"))
    for fr in _walker_frames(12, stamp0=0.0):
        fr.timestamp = fr.frame * period
        a.step(fr)
        b.step(FrameInput(fr.frame, fr.dets3d))
        np.testing.assert_allclose(_states(a), _states(b), atol=1e-9)


def test_the_predict_step_spans_the_real_time_not_the_frame_count():
    """Frames stamped two periods apart predict as frame indices two apart without stamps."""
    period = load_preset("jrdb").kalman.frame_period_s
    timed, counted = Tracker(load_preset("jrdb")), Tracker(load_preset("jrdb"))
    for k in range(10):
        d = _person((4.0 + 2 * k * period, 0.0))
        timed.step(FrameInput(k, d, timestamp=2 * k * period))
        counted.step(FrameInput(2 * k, d))
        np.testing.assert_allclose(_states(timed), _states(counted), atol=1e-9)
    plain = Tracker(load_preset("jrdb"))
    for k in range(10):
        plain.step(FrameInput(k, _person((4.0 + 2 * k * period, 0.0))))
    assert not np.allclose(_states(plain), _states(timed))  # the stamps do change the filter


def test_tracker2d_uses_timestamps_too():
    cfg = load_preset("kitti_2d")
    timed, counted = Tracker2D(cfg), Tracker2D(cfg)
    for k in range(8):
        box = np.array([[100.0 + 6 * k, 100.0, 160.0 + 6 * k, 200.0]])
        d2 = Detections2D(box, np.array([0.9]))
        timed.step(FrameInput(k, dets2d=d2, timestamp=0.3 * k))
        counted.step(FrameInput(3 * k, dets2d=d2))
        np.testing.assert_allclose(_states(timed), _states(counted), atol=1e-9)


# ------------------------------------------------------------------ the gap horizon
def _crowd(n_frames: int, dropout_after: int | None, rng_seed: int = 0) -> list[FrameInput]:
    """Six people walking (15 fps, stamped); with ``dropout_after`` the recording stops for one
    hour after that frame (the frame index goes on by one, as a rosbag's message count does)."""
    rng = np.random.default_rng(rng_seed)
    xy0 = np.column_stack([np.linspace(3, 13, 6), rng.uniform(-4, 4, 6)])
    v = rng.uniform(-1, 1, (6, 2))
    out = []
    for f in range(n_frames):
        t = f / FPS
        stamp = 1000.0 + t + (3600.0 if dropout_after is not None and f > dropout_after else 0)
        xy = xy0 + v * t
        boxes = np.column_stack([xy, np.zeros(6), np.tile([0.6, 0.5, 1.7, 0.0], (6, 1))])
        boxes[:, :2] += rng.normal(0, 0.05, (6, 2))
        out.append(FrameInput(f, Detections3D(boxes, np.full(6, 0.9)), timestamp=stamp))
    return out


def _ids(outs) -> list[list[int]]:
    return [sorted(int(i) for i in ts.ids) for ts in outs]


def _frame_ids(ts) -> set[int]:
    return {int(i) for i in ts.ids}


def test_one_hour_dropout_ends_the_tracks_and_differs_from_no_dropout():
    plain, dropped = Tracker(load_preset("jrdb")), Tracker(load_preset("jrdb"))
    a = [plain.step(fr) for fr in _crowd(40, None)]
    b = [dropped.step(fr) for fr in _crowd(40, 19)]
    assert _ids(a[:20]) == _ids(b[:20]) and len(a[19]) == 6  # the same until the dropout
    assert plain.stats.ended_by_gap == 0 and _frame_ids(a[39]) == _frame_ids(a[19])
    assert (dropped.stats.gaps, dropped.stats.ended_by_gap) == (1, 6)
    assert len(b[20]) == 0  # new tracks are tentative for n_init frames
    assert len(b[39]) == 6
    assert min(_frame_ids(b[39])) > max(_frame_ids(a[19]))  # new ids, never reused


def test_old_behaviour_without_horizon_ignores_the_dropout():
    """What the horizon fixes: with max_gap_s None the one-hour dropout tracks as no dropout
    (the same ids; timed by frame index the dropout does not exist)."""
    cfg = load_preset("jrdb").override({"lifecycle.max_gap_s": None})
    drop = [FrameInput(fr.frame, fr.dets3d) for fr in _crowd(40, 19)]
    plain = [FrameInput(fr.frame, fr.dets3d) for fr in _crowd(40, None)]
    a, b = Tracker(cfg), Tracker(cfg)
    assert _ids(a.step(fr) for fr in drop) == _ids(b.step(fr) for fr in plain)


def _gap_run(cfg: TrackerConfig, timed: bool, jump_m: float, speed: float = 0.0) -> tuple:
    """A person walking ``speed`` m/s along x from (5, 0) for frames 0..19; frames 20..69 never
    arrive; frames 70..79 see one person ``jump_m`` metres beyond the last position.
    (ids of the live tracks at frame 19, at frame 79; reported or not)."""
    period = cfg.kalman.frame_period_s
    trk = Tracker(cfg)
    live = {}
    for f in [*range(20), *range(70, 80)]:
        x = 5.0 + speed * min(f, 19) * period + (jump_m if f >= 20 else 0.0)
        trk.step(FrameInput(f, _person((x, 0.0)), timestamp=f * period if timed else None))
        live[f] = [int(i) for i in trk._tracks.ids]
    return live[19], live[79]


@pytest.mark.parametrize("preset", ["jrdb", "jrdb_sample", "kitti", "kitti_pedestrian"])
@pytest.mark.parametrize("timed", [True, False])
@pytest.mark.parametrize("speed", [0.0, 1.4])
def test_after_a_50_frame_gap_an_old_id_is_not_put_on_a_new_person_25_m_away(preset, timed, speed):
    cfg = load_preset(preset)
    before, after = _gap_run(cfg, timed, 25.0, speed)
    assert before and len(after) == 1 and not set(after) & set(before)


@pytest.mark.parametrize("timed", [True, False])
def test_without_the_horizon_the_old_id_jumps_to_another_person(timed):
    """The bug the horizon fixes (JRDB preset: a walker, then someone 10 m ahead after the gap
    takes the walker's id), and with the default horizon the newcomer gets a new id."""
    cfg = load_preset("jrdb")
    before, after = _gap_run(cfg.override({"lifecycle.max_gap_s": None}), timed, 10.0, 1.4)
    assert before == [1] and after == [1]
    before, after = _gap_run(cfg, timed, 10.0, 1.4)
    assert before == [1] and len(after) == 1 and after != [1]


def test_gap_within_the_horizon_keeps_the_tracks():
    trk = Tracker(load_preset("jrdb"))
    for fr in _walker_frames(10):
        trk.step(fr)
    ts = trk.step(FrameInput(20, _person((4.0 + 20 / FPS, 0.0)), timestamp=100.0 + 20 / FPS))
    assert trk.stats.gaps == 0 and [int(i) for i in ts.ids] == [1]


def test_max_gap_s_validated():
    assert TrackerConfig().lifecycle.max_gap_s == 1.0
    assert load_preset("jrdb").lifecycle.max_gap_s == 1.0
    assert TrackerConfig().override({"lifecycle.max_gap_s": None}).lifecycle.max_gap_s is None
    for bad in (0, -1.0, "1s"):
        with pytest.raises(ConfigError, match="max_gap_s"):
            TrackerConfig().override({"lifecycle.max_gap_s": bad})
    with pytest.raises(ConfigError, match="huge_cluster_tracks"):
        TrackerConfig().override({"association.huge_cluster_tracks": 0})


# ------------------------------------------------------------------ the huge-cluster bound
def _cluster_case(t: int, m: int, seed: int):
    rng = np.random.default_rng(seed)
    gate = rng.random((t, m)) < 0.6
    gate[np.arange(t), np.arange(t) % m] = True  # one connected cluster (with the row below)
    gate[:, 0] = True
    costs = np.where(gate, rng.uniform(-2, 2, (t, m)), 0.0)
    return costs, gate, np.full(t, 1.5)


def _params(limit: int, m_huge: int = 1) -> AssociationParams:
    ac = TrackerConfig().association
    ac.huge_cluster_tracks, ac.huge_cluster_m_best = limit, m_huge
    return AssociationParams.from_config(ac)


def test_below_the_limit_the_marginals_are_jpda_s():
    costs, gate, miss = _cluster_case(5, 4, 0)
    b, b0, n = _marginals_bounded(costs, gate, miss, gate_clusters(gate), _params(5))
    want_b, want_b0 = jpda_marginals(costs, gate, miss, 20, method="auto")
    assert n == 0
    np.testing.assert_allclose(b, want_b)
    np.testing.assert_allclose(b0, want_b0)


def _best_event_brute_force(costs, gate, miss) -> tuple[np.ndarray, np.ndarray]:
    """beta (T, M), beta0 (T,) of the single cheapest joint event, by enumeration."""
    t, m = gate.shape
    best, best_cost = None, np.inf
    for ev in itertools.product(*[[-1, *np.flatnonzero(gate[i])] for i in range(t)]):
        used = [j for j in ev if j >= 0]
        if len(used) != len(set(used)):
            continue
        c = sum(miss[i] if j < 0 else costs[i, j] for i, j in enumerate(ev))
        if c < best_cost:
            best, best_cost = ev, c
    assert best is not None
    beta, beta0 = np.zeros((t, m)), np.zeros(t)
    for i, j in enumerate(best):
        if j < 0:
            beta0[i] = 1.0
        else:
            beta[i, j] = 1.0
    return beta, beta0


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_above_the_limit_a_cluster_gets_its_best_joint_event(seed):
    costs, gate, miss = _cluster_case(5, 4, seed)
    b, b0, n = _marginals_bounded(costs, gate, miss, gate_clusters(gate), _params(4))
    want_b, want_b0 = _best_event_brute_force(costs, gate, miss)
    assert n == 1
    np.testing.assert_allclose(b, want_b)
    np.testing.assert_allclose(b0, want_b0)


def test_only_the_huge_cluster_falls_back():
    """A 5-track cluster beside a 2-track one (limit 4): the small one keeps exact JPDA."""
    big_costs, big_gate, _ = _cluster_case(5, 4, 4)
    costs = np.zeros((7, 6))
    gate = np.zeros((7, 6), dtype=bool)
    costs[:5, :4], gate[:5, :4] = big_costs, big_gate
    gate[5:, 4:] = True
    costs[5:, 4:] = [[0.1, 0.7], [0.4, -0.3]]
    miss = np.full(7, 1.5)
    b, b0, n = _marginals_bounded(costs, gate, miss, gate_clusters(gate), _params(4))
    exact_b, exact_b0 = jpda_marginals(costs[5:, 4:], gate[5:, 4:], miss[5:], method="exact")
    assert n == 1
    np.testing.assert_allclose(b[5:, 4:], exact_b)
    np.testing.assert_allclose(b0[5:], exact_b0)
    assert set(np.unique(b[:5])) <= {0.0, 1.0} and not b[:5, 4:].any() and not b[5:, :4].any()


# ------------------------------------------------------------------ the npz format
def test_npz_carries_timestamps_and_reads_old_files(tmp_path):
    frames = _walker_frames(4)
    write_detections_npz(tmp_path / "s.npz", frames)
    _, back = read_detections_npz(tmp_path / "s.npz")
    assert [fr.timestamp for fr in back] == [fr.timestamp for fr in frames]
    write_detections_npz(tmp_path / "old.npz", [FrameInput(f.frame, f.dets3d) for f in frames])
    with np.load(tmp_path / "old.npz") as z:
        assert "timestamps" not in z.files
    _, old = read_detections_npz(tmp_path / "old.npz")
    assert [fr.timestamp for fr in old] == [None] * 4


def test_npz_timestamps_must_cover_the_detection_frames(tmp_path):
    frames = _walker_frames(3)
    frames[2].timestamp = None
    write_detections_npz(tmp_path / "s.npz", frames)
    with pytest.raises(DetectionsFileError, match="frame 2 has detection rows but no entry"):
        read_detections_npz(tmp_path / "s.npz")


# ------------------------------------------------------------------ the pipeline
def test_run_sequence_hands_the_sensor_timestamps_to_the_tracker():
    from tracking.geometry.projection import CylindricalCamera
    from tracking.geometry.transforms import RigidTransform
    from tracking.pipeline.run import run_sequence
    from tracking.sources.frame import SensorFrame, SkipCounter

    cam = CylindricalCamera(width=64, height=16, focal_v=10.0, v0=8.0)
    stamps = [5.0, 5.1, 3605.1]  # a one-hour dropout between the last two frames

    class Source:
        name, camera, skips = "s", cam, SkipCounter()
        lidar_to_base = {"upper": RigidTransform.identity(), "lower": RigidTransform.identity()}

        def __iter__(self):
            img = np.zeros((16, 64, 3), np.uint8)
            for f, t in enumerate(stamps):
                yield SensorFrame("s", f, t, img, {"upper": np.zeros((0, 4))})

    class NoDetections:
        has3d = np.zeros(0, dtype=bool)

        def __len__(self) -> int:
            return 0

        def to_frame_input(self, frame: int, timestamp: float | None = None) -> FrameInput:
            return FrameInput(frame, timestamp=timestamp)

    seen: list[float | None] = []

    class Recorder:
        def step(self, frame: FrameInput):
            seen.append(frame.timestamp)
            return Tracker(load_preset("jrdb")).step(frame)

    run_sequence(Source(), lambda *a: NoDetections(), Recorder())  # type: ignore[arg-type]
    assert seen == stamps
