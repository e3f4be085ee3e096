"""The tracker end to end on small synthetic scenes, its input checks and random frames."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tracking.box_models import PinholeBoxModel
from tracking.config import ConfigError, TrackerConfig, load_preset
from tracking.geometry.boxes import KITTI_CAM_TO_GROUND
from tracking.geometry.projection import PinholeCamera
from tracking.geometry.transforms import RigidTransform
from tracking.lifecycle import CONFIRMED, DELETED, TENTATIVE, Lifecycle
from tracking.tracker import Tracker
from tracking.types import Detections2D, Detections3D, FrameInput, TrackerInputError

P2 = np.array(
    [
        [721.5377, 0.0, 609.5593, 44.85728],
        [0.0, 721.5377, 172.854, 0.2163791],
        [0, 0, 1, 0.002745884],
    ]
)


def model():
    return PinholeBoxModel(
        PinholeCamera(P2, 1242, 375, RigidTransform(KITTI_CAM_TO_GROUND.T, np.zeros(3)))
    )


def cars(frame, n=3):
    base = np.array(
        [
            [12.0, -3.0, -0.8, 4.0, 1.8, 1.5, 0.0],
            [20.0, 2.0, -0.8, 4.2, 1.8, 1.5, 0.0],
            [30.0, -6.0, -0.8, 4.0, 1.7, 1.5, 0.1],
        ]
    )[:n]
    vel = np.array([[5.0, 0.0], [-3.0, 0.0], [0.0, 1.0]])[:n]
    b = base.copy()
    b[:, :2] += vel * frame * 0.1
    return b, vel


def frame_of(f, boxes, with2d=True, m=None):
    b2 = None
    if with2d:
        b2, _ = (m or model()).project(boxes)
    return FrameInput(f, Detections3D(boxes, np.full(len(boxes), 5.0), b2))


def test_three_cars_keep_their_ids_and_learn_velocity():
    trk = Tracker(load_preset("kitti"), model())
    rng = np.random.default_rng(0)
    seen = []
    for f in range(40):
        b, vel = cars(f)
        noisy = b + rng.normal(0, 0.05, b.shape) * [1, 1, 1, 0, 0, 0, 1]
        out = trk.step(frame_of(f, noisy))
        seen.append(sorted(out.ids.tolist()))
    assert seen[0] == []  # tentative on its first frame (n_init 2)
    assert all(s == [1, 2, 3] for s in seen[1:])
    order = np.argsort(out.ids)
    np.testing.assert_allclose(out.velocities[order], vel, atol=0.3)
    np.testing.assert_allclose(out.boxes[order, :2], cars(39)[0][:, :2], atol=0.15)
    assert (out.confirmed & out.updated).all()


def test_track_ids_come_from_each_instance():
    a, b = Tracker(TrackerConfig()), Tracker(TrackerConfig())
    for trk in (a, b):
        for f in range(3):
            trk.step(frame_of(f, cars(f)[0], with2d=False))
    assert sorted(a.step(frame_of(3, cars(3)[0], False)).ids) == [1, 2, 3]
    assert sorted(b.step(frame_of(3, cars(3)[0], False)).ids) == [1, 2, 3]


def test_a_missed_track_is_deleted_after_n_term_and_never_reported_while_missing():
    cfg = load_preset("kitti")  # n_term 2
    trk = Tracker(cfg)
    for f in range(5):
        trk.step(frame_of(f, cars(f, 1)[0], False))
    out = trk.step(FrameInput(5))
    assert len(out) == 0 and trk.num_tracks == 1  # one miss: kept, not reported (max_misses 0)
    trk.step(FrameInput(6))
    assert trk.num_tracks == 0


def test_2d_only_detections_keep_a_track_alive():
    m = model()
    for second_round, alive in ((True, 1), (False, 0)):
        cfg = load_preset("kitti").override({"association.second_round_2d": second_round})
        trk = Tracker(cfg, m)
        for f in range(5):
            trk.step(frame_of(f, cars(f, 1)[0], m=m))
        for f in range(5, 9):
            b2, _ = m.project(cars(f, 1)[0])
            trk.step(FrameInput(f, Detections3D(), Detections2D(b2, np.ones(1))))
        assert trk.num_tracks == alive


def test_2d_only_detections_below_their_score_rule_are_dropped():
    """lifecycle.min_det_score_2d filters 2D-only rows (score 1.0 here); min_det_score, a rule
    on 3D detections, does not."""
    m = model()
    for over, alive in (
        ({"lifecycle.min_det_score_2d": 0.5}, 1),
        ({"lifecycle.min_det_score_2d": 1.5}, 0),
        ({"lifecycle.min_det_score": 1.5}, 1),  # the 3D rows score 5.0; the 2D rows are kept
    ):
        trk = Tracker(load_preset("kitti").override(over), m)
        for f in range(5):
            trk.step(frame_of(f, cars(f, 1)[0], m=m))
        for f in range(5, 9):
            b2, _ = m.project(cars(f, 1)[0])
            trk.step(FrameInput(f, Detections3D(), Detections2D(b2, np.ones(1))))
        assert trk.num_tracks == alive, over


def test_lifecycle_state_machine():
    lc = Lifecycle(n_init=2, n_term=2, tentative_n_term=1)
    state, hits, misses = lc.born(3)
    assert state.tolist() == [TENTATIVE] * 3
    state, hits, misses = lc.advance(state, hits, misses, np.array([True, False, True]))
    assert state.tolist() == [CONFIRMED, DELETED, CONFIRMED]
    state, hits, misses = lc.advance(state, hits, misses, np.array([False, False, True]))
    assert state.tolist() == [CONFIRMED, DELETED, CONFIRMED] and misses.tolist()[0] == 1
    state, hits, misses = lc.advance(state, hits, misses, np.array([False, False, False]))
    assert state.tolist() == [DELETED, DELETED, CONFIRMED]


def test_births_only_outside_every_gate():
    trk = Tracker(load_preset("kitti"))
    for f in range(3):
        trk.step(frame_of(f, cars(f, 1)[0], False))
    # a second detection 0.3 m from the first lies inside the track's gate: no new track
    near = np.concatenate([cars(3, 1)[0], cars(3, 1)[0] + [0.3, 0, 0, 0, 0, 0, 0]])
    trk.step(FrameInput(3, Detections3D(near, np.ones(2))))
    assert trk.stats.births == 1 and trk.num_tracks == 1
    far = np.concatenate([cars(4, 1)[0], cars(4, 1)[0] + [0, 15, 0, 0, 0, 0, 0]])
    trk.step(FrameInput(4, Detections3D(far, np.ones(2))))
    assert trk.stats.births == 2 and trk.num_tracks == 2


def test_touching_footprints_do_not_crash():
    a = np.array([[12.0, 0.0, -0.8, 0.8, 0.6, 1.7, 0.0], [12.0, 0.6, -0.8, 0.8, 0.6, 1.7, 0.0]])
    trk = Tracker(load_preset("kitti"), model())
    for f in range(5):
        out = trk.step(frame_of(f, a))
    assert sorted(out.ids.tolist()) == [1, 2]


def appearance_scene(cost: str) -> dict:
    """Two walkers meet and turn back: constant velocity predicts that they cross, so without
    appearance the tracks swap; the features (one-hot per person) say they turned back."""
    cfg = load_preset("kitti").override({"association.cost": cost, "kalman.heading_flip": False})
    trk = Tracker(cfg)
    feats = np.array([[1.0, 0.0], [0.0, 1.0]])
    ids_by_person: dict = {}
    for f in range(40):
        y = abs(f * 0.1 - 1.5) + 0.05
        b = np.array([[10.0, -y, -0.8, 0.8, 0.6, 1.7, 0.0], [10.0, y, -0.8, 0.8, 0.6, 1.7, 0.0]])
        out = trk.step(FrameInput(f, Detections3D(b, np.ones(2), None, feats)))
        if len(out) == 2 and y > 0.5:
            for k in range(2):
                j = int(np.argmin(np.linalg.norm(out.boxes[k, :2] - b[:, :2], axis=1)))
                ids_by_person.setdefault(j, set()).add(int(out.ids[k]))
    return ids_by_person


def test_appearance_keeps_identities_where_motion_alone_swaps_them():
    assert appearance_scene("appearance") == {0: {1}, 1: {2}}
    assert appearance_scene("entropy") == {0: {1}, 1: {2}}
    assert appearance_scene("sum") == {0: {1}, 1: {2}}
    assert appearance_scene("iou") != {0: {1}, 1: {2}}


def test_frames_must_increase():
    trk = Tracker(TrackerConfig())
    trk.step(FrameInput(3))
    with pytest.raises(TrackerInputError, match="frame 3 given after frame 3"):
        trk.step(FrameInput(3))
    with pytest.raises(TrackerInputError, match="frame 1 given after frame 3"):
        trk.step(FrameInput(1))


def test_bad_rows_are_skipped_and_counted_or_raised():
    boxes = np.array(
        [[10.0, 0, 0, 4, 2, 1.5, 0], [10.0, 5, 0, 4, np.nan, 1.5, 0], [10.0, 9, 0, 4, 2, -1.0, 0]]
    )
    trk = Tracker(TrackerConfig())
    trk.step(FrameInput(0, Detections3D(boxes, np.ones(3))))
    assert trk.stats.skipped_rows_3d == 2 and trk.num_tracks == 1
    strict = Tracker(TrackerConfig(on_bad_detection="raise"))
    with pytest.raises(TrackerInputError, match=r"frame 0: 3D detection row 1 field 'w' = nan"):
        strict.step(FrameInput(0, Detections3D(boxes, np.ones(3))))
    with pytest.raises(TrackerInputError, match=r"frame 7: 2D detection row 0"):
        strict.step(FrameInput(7, dets2d=Detections2D(np.array([[5.0, 5, 1, 1]]), np.ones(1))))


def test_wrong_shapes_and_feature_lengths_raise():
    trk = Tracker(TrackerConfig())
    with pytest.raises(TrackerInputError, match=r"frame 0: dets3d.boxes must be \(N, 7\)"):
        trk.step(FrameInput(0, Detections3D(np.zeros((2, 6)), np.ones(2))))
    b = cars(0, 2)[0]
    trk.step(FrameInput(1, Detections3D(b, np.ones(2), None, np.ones((2, 8)))))
    with pytest.raises(TrackerInputError, match="features has length 4, earlier frames had 8"):
        trk.step(FrameInput(2, Detections3D(b, np.ones(2), None, np.ones((2, 4)))))
    with pytest.raises(TrackerInputError, match="scores has 1 rows, boxes 2"):
        trk.step(FrameInput(3, Detections3D(b, np.ones(1))))


def test_config_rejects_unknown_keys_and_bad_choices():
    with pytest.raises(ConfigError, match="unknown key"):
        TrackerConfig.from_dict({"association": {"p_asn": 0.5}})
    with pytest.raises(ConfigError, match="not one of"):
        TrackerConfig.from_dict({"association": {"cost": "magic"}})
    with pytest.raises(ConfigError, match="not found"):
        load_preset("nope")
    # a NaN score rule would drop everything without a word (every comparison is False)
    for key in ("lifecycle.min_det_score", "lifecycle.min_det_score_2d", "output.min_mean_score"):
        with pytest.raises(ConfigError, match=f"{key.split('.')[1]}: nan must be a number"):
            load_preset("kitti").override({key: float("nan")})
    assert load_preset("kitti").override({"lifecycle.min_det_score": float("-inf")})
    assert (
        load_preset("jrdb").lifecycle.n_term == 5
        and load_preset("kitti").association.p_assn == 0.65
    )


finite = st.floats(-50, 50, allow_nan=False)
anyfloat = st.one_of(
    finite, st.just(float("nan")), st.just(float("inf")), st.just(0.0), st.just(-1.0)
)


@st.composite
def random_frames(draw):
    n_frames = draw(st.integers(1, 6))
    frames = []
    f = 0
    for _ in range(n_frames):
        f += draw(st.integers(1, 3))
        n = draw(st.integers(0, 6))
        rows = draw(st.lists(st.lists(anyfloat, min_size=7, max_size=7), min_size=n, max_size=n))
        boxes = np.array(rows, dtype=np.float64).reshape(n, 7)
        # mostly plausible sizes so that tracks form, with some bad ones drawn above
        boxes[:, 3:6] = np.where(
            np.isfinite(boxes[:, 3:6]), np.abs(np.nan_to_num(boxes[:, 3:6])) % 5, boxes[:, 3:6]
        )
        m = draw(st.integers(0, 3))
        b2 = np.array(
            draw(
                st.lists(
                    st.lists(st.floats(-100, 1400), min_size=4, max_size=4), min_size=m, max_size=m
                )
            )
        ).reshape(m, 4)
        frames.append(FrameInput(f, Detections3D(boxes, np.ones(n)), Detections2D(b2, np.ones(m))))
    return frames


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_frames())
def test_random_frames_never_crash(frames):
    trk = Tracker(load_preset("kitti"), model())
    for fr in frames:
        out = trk.step(fr)
        assert np.isfinite(out.boxes).all()
        assert len(set(out.ids.tolist())) == len(out)


def test_hit_rule_by_detection_probability_keeps_a_split_track():
    for hit_min_prob, survives in ((None, False), (0.5, True)):
        cfg = load_preset("kitti").override({"lifecycle.hit_min_prob": hit_min_prob})
        trk = Tracker(cfg)
        trk.step(frame_of(0, cars(0, 1)[0], False))
        # two detections inside the tentative track's gate share its probability (< p_assn each)
        near = np.concatenate(
            [cars(1, 1)[0] + [0.15, 0, 0, 0, 0, 0, 0], cars(1, 1)[0] - [0.15, 0, 0, 0, 0, 0, 0]]
        )
        trk.step(FrameInput(1, Detections3D(near, np.ones(2))))
        assert (trk.num_tracks == 1) == survives


def test_2d_variant_tracks_pixel_boxes_with_velocity():
    from tracking.tracker2d import Tracker2D

    trk = Tracker2D(load_preset("kitti"))
    for f in range(30):
        b = np.array(
            [[100.0 + 5 * f, 100, 160.0 + 5 * f, 150], [600.0, 120 - 2 * f, 640, 200 - 2 * f]]
        )
        out = trk.step(FrameInput(f, dets2d=Detections2D(b, np.ones(2))))
    order = np.argsort(out.ids)
    assert out.ids[order].tolist() == [1, 2]
    np.testing.assert_allclose(out.boxes2d[order], b, atol=2.0)
    np.testing.assert_allclose(out.velocities[order], [[50.0, 0.0], [0.0, -20.0]], atol=5.0)
    assert np.isnan(out.boxes).all()


def test_2d_only_round_uses_2d_appearance():
    m = model()
    fa, fb = np.array([[1.0, 0.0]]), np.array([[0.0, 1.0]])
    chosen = {}
    for cost in ("appearance", "iou"):
        cfg = load_preset("kitti").override(
            {"association.cost": cost, "output.box2d": "detection", "lifecycle.n_term": 5}
        )
        trk = Tracker(cfg, m)
        b = np.array([[15.0, 0.0, -0.8, 0.8, 0.6, 1.7, 0.0]])
        for f in range(4):
            b2, _ = m.project(b)
            trk.step(FrameInput(f, Detections3D(b, np.ones(1), b2, None, fa)))
        hull, _ = m.project(b)
        near_b = hull + [4.0, 0, 4.0, 0]  # closer, wrong person
        far_a = hull + [-9.0, 0, -9.0, 0]  # farther, the tracked person's feature
        out = trk.step(
            FrameInput(
                4,
                dets2d=Detections2D(
                    np.concatenate([near_b, far_a]), np.ones(2), np.concatenate([fb, fa])
                ),
            )
        )
        assert len(out) == 1
        chosen[cost] = (
            "a"
            if np.allclose(out.boxes2d[0], far_a[0])
            else "b"
            if np.allclose(out.boxes2d[0], near_b[0])
            else "?"
        )
    assert chosen == {"appearance": "a", "iou": "b"}


def test_2d_feature_length_must_not_change():
    trk = Tracker(TrackerConfig())
    trk.step(
        FrameInput(0, dets2d=Detections2D(np.array([[1.0, 1, 5, 5]]), np.ones(1), np.ones((1, 3))))
    )
    with pytest.raises(
        TrackerInputError, match="dets2d.features has length 2, earlier frames had 3"
    ):
        trk.step(
            FrameInput(
                1, dets2d=Detections2D(np.array([[1.0, 1, 5, 5]]), np.ones(1), np.ones((1, 2)))
            )
        )


def test_mahalanobis_weight_prefers_the_kinematically_closer_detection():
    # two detections with the same IoU-free cost (far from overlapping) in one track's gate
    base = {"kalman.meas_std_3d": [1.0] * 6 + [0.3]}
    picks = {}
    for w in (0.0, 1.0):
        trk = Tracker(load_preset("kitti").override({**base, "association.mahalanobis_weight": w}))
        for f in range(3):
            trk.step(frame_of(f, cars(f, 1)[0], False))
        b = cars(3, 1)[0]
        two = np.concatenate([b + [0, 4.4, 0, 0, 0, 0, 0], b + [0, -2.3, 0, 0, 0, 0, 0]])
        trk.step(FrameInput(3, Detections3D(two, np.ones(2))))
        picks[w] = float(trk._tracks.x[0, 1] - b[0, 1])
    # with the kinematic term the update leans to the nearer detection (-2.3 m)
    assert picks[1.0] < picks[0.0]


def test_reported_2d_box_projects_the_filtered_state_also_when_3d_boxes_are_detections():
    """output.box3d=detection swaps the reported 3D box only; the projected 2D box stays the
    filtered state's (a regression: the swap once leaked into the projection)."""
    rng = np.random.default_rng(4)
    frames = []
    for f in range(12):
        b, _ = cars(f)
        b = b + np.r_[rng.normal(0, 0.3, 3), 0, 0, 0, 0]
        frames.append(FrameInput(f, Detections3D(b, np.full(len(b), 5.0))))
    runs = {}
    for box3d in ("filtered", "detection"):
        cfg = load_preset("kitti").override({"output.box3d": box3d})
        trk = Tracker(cfg, model())
        runs[box3d] = [trk.step(fr) for fr in frames][-1]
    filt, det = runs["filtered"], runs["detection"]
    assert len(det) == 3 and not np.allclose(det.boxes, filt.boxes)
    hull, _ = model().project(filt.boxes)
    hull = model().to_image(hull)
    np.testing.assert_allclose(det.boxes2d, hull)
    np.testing.assert_allclose(filt.boxes2d, hull)


def test_yaw_from_motion_reports_the_velocity_direction_of_moving_tracks_only():
    """output.yaw_from_motion_speed: the cars of ``cars`` move at 5, 3 and 1 m/s along +x, -x
    and +y with detected yaws 0, 0 and 0.1. At 2 m/s the first two report their direction of
    travel (0 and pi, wrapped to -pi) and the slow third its filtered yaw; the state is the same
    as without the option (the rule changes the reported box only)."""
    frames = [frame_of(f, cars(f)[0], with2d=False) for f in range(30)]
    runs = {}
    for speed in (None, 2.0):
        trk = Tracker(load_preset("kitti").override({"output.yaw_from_motion_speed": speed}))
        runs[speed] = [trk.step(fr) for fr in frames][-1]
    plain, motion = runs[None], runs[2.0]
    order = np.argsort(motion.ids)
    yaw = motion.boxes[order, 6]
    assert abs(yaw[0]) < 0.02 and abs(abs(yaw[1]) - np.pi) < 0.02
    np.testing.assert_allclose(yaw[2], plain.boxes[np.argsort(plain.ids)][2, 6])
    np.testing.assert_allclose(motion.boxes[:, :6], plain.boxes[:, :6])
    np.testing.assert_allclose(motion.velocities, plain.velocities)


def test_yaw_from_motion_speed_validated():
    """None (the default, off) or a speed > 0 m/s; anything else names the key."""
    assert TrackerConfig().output.yaw_from_motion_speed is None
    assert load_preset("jrdb_bench").output.yaw_from_motion_speed == 0.3
    on = TrackerConfig().override({"output.yaw_from_motion_speed": 0.5})
    assert on.output.yaw_from_motion_speed == 0.5
    for bad in (0, -0.3, float("nan"), "fast", True):
        with pytest.raises(
            ConfigError, match=r"output\.yaw_from_motion_speed: .* must be a number > 0"
        ):
            TrackerConfig().override({"output.yaw_from_motion_speed": bad})


def test_motion_yaw_against_a_loop():
    from tracking.kalman import motion_yaw

    rng = np.random.default_rng(1)
    yaw, vel = rng.uniform(-3, 3, 50), rng.normal(0, 1, (50, 2))
    got = motion_yaw(yaw, vel, 1.0)
    for k in range(50):
        speed = (vel[k, 0] ** 2 + vel[k, 1] ** 2) ** 0.5
        want = np.arctan2(vel[k, 1], vel[k, 0]) if speed >= 1.0 else yaw[k]
        assert got[k] == pytest.approx(want)
    np.testing.assert_array_equal(
        motion_yaw(np.array([0.5, 0.5]), np.array([[0.0, 1.0], [-1.0, 0.0]]), 1.0),
        [np.pi / 2, -np.pi],
    )


def test_appearance_offset_and_temperature_validated():
    """The 'sum' cost's offset is any finite number; the temperature a number > 0."""
    cfg = TrackerConfig().override(
        {"association.cost": "sum", "association.appearance_offset": -0.5}
    )
    assert cfg.association.appearance_offset == -0.5
    for bad in (float("nan"), float("inf"), "near", True):
        with pytest.raises(
            ConfigError, match=r"association\.appearance_offset: .* must be a finite number"
        ):
            TrackerConfig().override({"association.appearance_offset": bad})
    for bad in (0, -0.2, float("nan")):
        with pytest.raises(ConfigError, match=r"association\.appearance_temperature: .* > 0"):
            TrackerConfig().override({"association.appearance_temperature": bad})


def test_sum_cost_adds_the_offset_appearance_term_to_the_iou_term():
    """cost 'sum': pair cost = (1 - IoU) / T_iou + (d2 - offset) / T_app; the offset only
    applies to 'sum' (the other rules compare or replace costs, an offset changes nothing)."""
    from tracking.costs import appearance_cost, iou3d_cost

    box = np.array([[10.0, 0.0, -0.8, 0.8, 0.6, 1.7, 0.0]])
    f0, f1 = np.array([[0.6, 0.8]]), np.array([[1.0, 0.0]])
    over = {"association.appearance_temperature": 0.2, "association.appearance_offset": 1.5}
    for cost in ("sum", "entropy"):
        trk = Tracker(load_preset("kitti").override({"association.cost": cost, **over}))
        trk.step(FrameInput(0, Detections3D(box, np.ones(1), None, f0)))
        moved = box + np.array([[0.2, 0.1, 0, 0, 0, 0, 0]])
        choice = trk._cost_3d(Detections3D(moved, np.ones(1), None, f1))
        pair = np.zeros(1, dtype=np.int64)
        d2 = float(appearance_cost(f0, f1)[0])
        want = (d2 - 1.5) / 0.2 if cost == "sum" else d2 / 0.2
        assert choice.appearance(pair, pair)[0] == pytest.approx(want)
        assert choice.rule == cost
        iou_t = trk.cfg.association.iou_temperature
        want_iou = iou3d_cost(trk._tracks.x[:1, :7], moved)[0] / iou_t
        assert choice.iou(pair, pair)[0] == pytest.approx(want_iou)


def test_cost_rule_of_each_round():
    """'sum' reaches the 2D variant's association as 'sum'; the 3D tracker's 2D-only round keeps
    the paper's 'entropy' (the fit is the fused feature's); 'appearance' passes through both."""
    from tracking.tracker2d import Tracker2D

    b = np.array([[100.0, 100, 160, 150]])
    feats = np.array([[1.0, 0.0]])
    for cost, want in (("sum", "sum"), ("entropy", "appearance"), ("appearance", "appearance")):
        trk = Tracker2D(load_preset("kitti").override({"association.cost": cost}))
        trk.step(FrameInput(0, dets2d=Detections2D(b, np.ones(1), feats)))
        assert trk._cost(Detections2D(b, np.ones(1), feats)).rule == want
    for cost, want in (("sum", "entropy"), ("appearance", "appearance")):
        trk3 = Tracker(load_preset("kitti").override({"association.cost": cost}))
        f2 = Detections2D(b, np.ones(1), feats)
        trk3._tracks.ensure("feat2d", 2)
        choice = trk3._cost_2d(f2, np.zeros(0, dtype=np.int64), np.zeros((0, 4)))
        assert choice.rule == want


def _thin_frame(f, m, points):
    """One car's 3D detection with its projected 2D box and ``points`` LiDAR points in its box."""
    b = cars(f, 1)[0]
    b2, _ = m.project(b)
    return FrameInput(f, Detections3D(b, np.full(1, 5.0), b2, points=np.array([points])))


def test_thin_boxes_become_2d_only_detections():
    """lifecycle.min_box_points: a 3D box with fewer LiDAR points starts no track and, through
    the 2D-only round, still keeps a track alive; the same box with enough points starts one."""
    m = model()
    cfg = load_preset("kitti").override({"lifecycle.min_box_points": 10})
    trk = Tracker(cfg, m)
    for f in range(3):
        trk.step(_thin_frame(f, m, 3))
    assert trk.stats.births == 0 and trk.stats.thin_boxes_to_2d == 3
    trk.step(_thin_frame(3, m, 10))  # 10 points: a 3D detection
    assert trk.stats.births == 1
    for f in range(4, 10):  # thin from here on: 2D-only round matches keep the track
        trk.step(_thin_frame(f, m, 2))
    assert trk.num_tracks == 1 and trk.stats.births == 1 and trk.stats.thin_boxes_to_2d == 9
    # without the 2D-only round the same thin boxes let the track end after n_term misses
    off = Tracker(cfg.override({"association.second_round_2d": False}), m)
    off.step(_thin_frame(0, m, 50))
    for f in range(1, 5):
        off.step(_thin_frame(f, m, 2))
    assert off.num_tracks == 0
    # off by default, and rows without a count are kept
    default = Tracker(load_preset("kitti"), m)
    default.step(_thin_frame(0, m, 0))
    counted = Tracker(cfg, m)
    b = cars(0, 1)[0]
    counted.step(FrameInput(0, Detections3D(b, np.full(1, 5.0))))
    assert default.stats.births == 1 and counted.stats.births == 1


def test_thin_boxes_without_a_2d_box_are_dropped_and_counted():
    cfg = load_preset("kitti").override({"lifecycle.min_box_points": 10})
    trk = Tracker(cfg, model())
    b = np.concatenate([cars(0, 2)[0]])
    b2, _ = model().project(b)
    b2[1] = np.nan  # the second has no 2D box
    trk.step(FrameInput(0, Detections3D(b, np.full(2, 5.0), b2, points=np.array([1, 2]))))
    assert trk.stats.thin_boxes_to_2d == 2 and trk.stats.thin_boxes_dropped == 1
    assert trk.stats.births == 0


def test_thin_box_features_join_the_2d_only_detections_or_raise():
    m = model()
    cfg = load_preset("kitti").override({"lifecycle.min_box_points": 10})
    b = cars(0, 1)[0]
    b2, _ = m.project(b)
    other = Detections2D(b2 + [300, 0, 300, 0], np.ones(1), np.ones((1, 4)))
    thin = Detections3D(b, np.ones(1), b2, points=np.array([1]))
    with pytest.raises(TrackerInputError, match="min_box_points.*features2d"):
        Tracker(cfg, m).step(FrameInput(0, thin, other))
    trk = Tracker(cfg, m)
    d3, d2 = trk._demote_thin_boxes(
        Detections3D(b, np.ones(1), b2, features2d=np.full((1, 4), 2.0), points=np.array([1])),
        other,
        0,
    )
    assert len(d3) == 0 and d2.boxes.tolist() == [other.boxes[0].tolist(), b2[0].tolist()]
    assert d2.features is not None and d2.features[:, 0].tolist() == [1.0, 2.0]


def test_point_counts_must_be_integers_of_one_per_row():
    trk = Tracker(load_preset("kitti"))
    b = cars(0, 2)[0]
    for bad in (np.array([1.5, 2.0]), np.array([1])):
        with pytest.raises(TrackerInputError, match="dets3d.points"):
            trk.step(FrameInput(0, Detections3D(b, np.ones(2), points=bad)))
