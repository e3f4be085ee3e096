"""The KITTI 2D variant: its config check, input checks and mixed-feature frames."""

from __future__ import annotations

import numpy as np
import pytest

from tracking.config import ConfigError, TrackerConfig, load_preset, non_default
from tracking.tracker2d import UNHONOURED_KEYS, Tracker2D
from tracking.types import Detections2D, FrameInput, TrackerInputError


def walkers(f: int) -> np.ndarray:
    return np.array(
        [[100.0 + 5 * f, 100, 160.0 + 5 * f, 150], [600.0, 120 - 2 * f, 640, 200 - 2 * f]]
    )


def test_shipped_2d_preset_loads():
    trk = Tracker2D(load_preset("kitti_2d"))
    out = trk.step(FrameInput(0, dets2d=Detections2D(walkers(0), np.ones(2))))
    assert trk.num_tracks == 2 and len(out) == 0  # tentative until n_init


@pytest.mark.parametrize(
    "key, value",
    [
        ("association.update_2d", False),
        ("kalman.meas_std_2d_px", 4.0),
        ("lifecycle.hit_min_prob", 0.5),
        ("output.box2d", "detection"),
    ],
)
def test_a_key_the_2d_variant_ignores_is_rejected_by_name(key, value):
    cfg = load_preset("kitti_2d").override({key: value})
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        Tracker2D(cfg)


def test_every_ignored_key_is_named_and_a_3d_preset_is_refused():
    with pytest.raises(ConfigError) as err:
        Tracker2D(load_preset("kitti_car"))
    msg = str(err.value)
    for key in ("association.skip_2d_update_if_truncated", "output.box2d"):
        assert key in msg
    # keys it uses are not in the list, and every listed key exists
    assert "association.p_assn" not in UNHONOURED_KEYS
    assert non_default(TrackerConfig(), UNHONOURED_KEYS) == {}
    honoured = {
        "association.p_assn": 0.5,
        "lifecycle.n_term": 3,
        "association.mahalanobis_weight": 1.0,
    }
    Tracker2D(load_preset("kitti_2d").override(honoured))


def test_bad_boxes_are_counted_or_raised():
    bad = np.array([[10.0, 10, 5, 20], [0, 0, 10, np.nan], [0, 0, 10, 10]])
    trk = Tracker2D(load_preset("kitti_2d"))
    trk.step(FrameInput(0, dets2d=Detections2D(bad, np.ones(3))))
    assert trk.stats.skipped_rows_2d == 2 and trk.num_tracks == 1
    strict = Tracker2D(load_preset("kitti_2d").override({"on_bad_detection": "raise"}))
    with pytest.raises(TrackerInputError, match="frame 0: 2D detection row 0"):
        strict.step(FrameInput(0, dets2d=Detections2D(bad, np.ones(3))))
    with pytest.raises(TrackerInputError, match=r"dets2d.boxes must be \(M, 4\)"):
        strict.step(FrameInput(0, dets2d=Detections2D(np.zeros((2, 5)), np.ones(2))))


def test_frames_with_and_without_features_keep_tracks_aligned():
    """Tracks born without a feature get NaN rows: the appearance cost falls back to IoU there."""
    trk = Tracker2D(load_preset("kitti_2d"))
    for f in range(12):
        b = walkers(f)
        if f % 3 == 1:  # a third, short-lived detection in feature-less frames
            b = np.concatenate([b, [[900.0, 50, 950, 120]]])
        feats = None if f % 3 == 1 else np.eye(2, 4)
        out = trk.step(FrameInput(f, dets2d=Detections2D(b, np.ones(len(b)), feats)))
    assert trk._tracks.feat is not None and len(trk._tracks.feat) == trk.num_tracks
    order = np.argsort(out.ids)
    assert out.ids[order].tolist() == [1, 2]
    np.testing.assert_allclose(out.boxes2d[order], walkers(11), atol=2.0)
