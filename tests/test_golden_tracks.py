"""Golden tests: the trackers' whole output on seeded sequences, pinned before refactoring.

Each scenario is built from a seeded generator here (no files), tracked with a shipped preset,
and compared with ``tests/golden/<name>.json``: every frame's track ids and boxes. A refactor that
changes behaviour changes these numbers. Regenerate (only for an intended behaviour change, and
say why in the commit) with ``JRMOT_UPDATE_GOLDEN=1 pytest tests/test_golden_tracks.py``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from tracking.box_models import CylindricalBoxModel
from tracking.config import load_preset
from tracking.geometry.projection import CylindricalCamera
from tracking.tracker import Tracker
from tracking.tracker2d import Tracker2D
from tracking.types import Detections2D, Detections3D, FrameInput, TrackSet

GOLDEN = Path(__file__).parent / "golden"
FRAMES = 80
FPS = 15.0


def _walkers(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(n, 2) start positions around the robot (base frame, metres) and (n, 2) velocities (m/s)."""
    r = rng.uniform(2.0, 12.0, n)
    a = rng.uniform(-np.pi, np.pi, n)
    xy = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
    heading = rng.uniform(-np.pi, np.pi, n)
    speed = rng.uniform(0.0, 1.4, n)
    return xy, np.stack([speed * np.cos(heading), speed * np.sin(heading)], axis=1)


def _shrink(b2: np.ndarray, scale: tuple[float, float]) -> np.ndarray:
    """(N, 4) boxes scaled about their centres by (width, height) factors."""
    c = (b2[:, :2] + b2[:, 2:]) / 2
    half = (b2[:, 2:] - b2[:, :2]) / 2 * np.asarray(scale)
    return np.column_stack([c - half, c + half])


def crowd_frames(
    seed: int, model: CylindricalBoxModel, hull_scale: tuple[float, float] = (1.0, 1.0)
) -> list[FrameInput]:
    """A 360-degree crowd of 14 people: noisy 3D boxes with 2D boxes and features, misses,
    clutter, and some 2D-only detections (people whose 3D box was lost). 2D boxes are the
    projected hulls scaled by ``hull_scale`` (a detector's box is narrower than the hull)."""
    rng = np.random.default_rng(seed)
    n = 14
    xy0, vel = _walkers(rng, n)
    ident = rng.normal(size=(n, 16))
    size = np.stack(
        [rng.uniform(0.5, 0.9, n), rng.uniform(0.4, 0.7, n), rng.uniform(1.5, 1.9, n)], 1
    )
    frames = []
    for f in range(FRAMES):
        t = f / FPS
        xy = xy0 + vel * t
        yaw = np.arctan2(vel[:, 1], vel[:, 0])
        truth = np.column_stack([xy, np.full(n, -0.2), size, yaw])
        seen = rng.random(n) > 0.15
        lost3d = seen & (rng.random(n) < 0.1)
        keep3 = seen & ~lost3d
        b = truth[keep3].copy()
        b[:, :2] += rng.normal(0, 0.12, (len(b), 2))
        b[:, 3:6] *= rng.uniform(0.9, 1.1, (len(b), 3))
        b[:, 6] += rng.normal(0, 0.2, len(b))
        n_fp = int(rng.integers(0, 3))
        fp_xy, _ = _walkers(rng, n_fp)
        fp = np.column_stack([fp_xy, np.full(n_fp, -0.2), np.tile([0.7, 0.6, 1.7, 0.0], (n_fp, 1))])
        boxes = np.vstack([b, fp])
        scores = np.concatenate([rng.uniform(0.5, 1.0, len(b)), rng.uniform(0.1, 0.6, n_fp)])
        feats = np.vstack([ident[keep3], rng.normal(size=(n_fp, 16))]) + rng.normal(
            0, 0.3, (len(boxes), 16)
        )
        b2 = _shrink(model.project(boxes)[0], hull_scale)
        b2 = b2 + rng.normal(0, 2.0, b2.shape)
        lost = truth[lost3d]
        o2 = _shrink(model.project(lost)[0], hull_scale)
        d3 = Detections3D(boxes, scores, b2, feats, feats.copy())
        f2 = ident[lost3d] + rng.normal(0, 0.3, (len(lost), 16))
        d2 = Detections2D(o2 + rng.normal(0, 2.0, o2.shape), rng.uniform(0.5, 1.0, len(lost)), f2)
        frames.append(FrameInput(f, d3, d2))
    return frames


def pixel_frames(seed: int) -> list[FrameInput]:
    """Eight image boxes moving across a 1242x375 image, with misses and clutter (2D variant)."""
    rng = np.random.default_rng(seed)
    n = 8
    c0 = np.stack([rng.uniform(100, 1100, n), rng.uniform(120, 260, n)], 1)
    v = rng.normal(0, 60.0, (n, 2))
    wh = np.stack([rng.uniform(30, 120, n), rng.uniform(40, 150, n)], 1)
    frames = []
    for f in range(FRAMES):
        c = c0 + v * f / 10.0
        keep = rng.random(n) > 0.15
        cc = c[keep] + rng.normal(0, 2.0, (int(keep.sum()), 2))
        s = wh[keep] * rng.uniform(0.95, 1.05, (int(keep.sum()), 2))
        boxes = np.column_stack([cc - s / 2, cc + s / 2])
        n_fp = int(rng.integers(0, 2))
        fpc = rng.uniform([100, 100], [1100, 300], (n_fp, 2))
        boxes = np.vstack([boxes, np.column_stack([fpc - 30, fpc + 30])])
        scores = np.concatenate([rng.uniform(0.5, 1.0, int(keep.sum())), rng.uniform(0, 0.5, n_fp)])
        frames.append(FrameInput(f, dets2d=Detections2D(boxes, scores)))
    return frames


def _as_rows(out: list[TrackSet]) -> list[dict]:
    return [
        {
            "frame": ts.frame,
            "ids": [int(i) for i in ts.ids],
            "boxes": np.round(ts.boxes, 9).tolist(),
            "boxes2d": np.round(np.nan_to_num(ts.boxes2d, nan=-1.0), 6).tolist(),
        }
        for ts in out
    ]


def _check(name: str, rows: list[dict]) -> None:
    path = GOLDEN / f"{name}.json"
    if os.environ.get("JRMOT_UPDATE_GOLDEN") == "1":
        path.parent.mkdir(exist_ok=True)
        path.write_text(json.dumps(rows, indent=0) + "\n")
        pytest.skip(f"golden file {path} rewritten")
    want = json.loads(path.read_text())
    assert [r["frame"] for r in rows] == [r["frame"] for r in want]
    for got, exp in zip(rows, want, strict=True):
        assert got["ids"] == exp["ids"], f"frame {got['frame']}: ids differ"
        np.testing.assert_allclose(
            np.reshape(got["boxes"], (-1, 7)), np.reshape(exp["boxes"], (-1, 7)), atol=1e-6
        )
        np.testing.assert_allclose(
            np.reshape(got["boxes2d"], (-1, 4)), np.reshape(exp["boxes2d"], (-1, 4)), atol=1e-4
        )


@pytest.mark.parametrize("seed", [0, 1])
def test_crowd_tracks_paper_preset_match_golden(seed):
    """JRDB resolution (3760x480), the paper's JRDB preset."""
    model = CylindricalBoxModel(CylindricalCamera(3760, 480, 482.924, 209.383))
    trk = Tracker(load_preset("jrdb"), model)
    out = [trk.step(fr) for fr in crowd_frames(seed, model)]
    assert sum(len(ts) for ts in out) > 400  # the scenario really tracks people
    _check(f"crowd_jrdb_seed{seed}", _as_rows(out))


def test_crowd_tracks_sample_preset_match_golden():
    """The generated set's resolution (1128x144) and its tuned preset (hull-scaled 2D boxes)."""
    model = CylindricalBoxModel(CylindricalCamera(1128, 144, 144.877, 62.815))
    # the preset's sharp IoU likelihood (0.1) is tuned to the demo's detections; these boxes
    # scatter more, and at 0.1 almost no track is ever confirmed
    cfg = load_preset("jrdb_sample").override({"association.iou_temperature": 0.5})
    trk = Tracker(cfg, model)
    out = [trk.step(fr) for fr in crowd_frames(2, model, tuple(cfg.kalman.hull_scale_2d))]
    assert sum(len(ts) for ts in out) > 200
    _check("crowd_jrdb_sample_seed2", _as_rows(out))


def test_pixel_tracks_match_golden():
    trk = Tracker2D(load_preset("kitti_2d"))
    out = [trk.step(fr) for fr in pixel_frames(3)]
    assert sum(len(ts) for ts in out) > 100
    _check("pixels_kitti_2d_seed3", _as_rows(out))
