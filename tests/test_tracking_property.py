"""Property test of the trackers on hostile input: a seeded random stream of frames with gaps
(1 to 2000 frames), duplicated and non-increasing timestamps, NaN timestamps, duplicated
detections, exactly touching boxes, NaN/inf/zero-size rows and broken 2D boxes.

Every frame must pass without an exception, report finite boxes, velocities and scores, keep
finite states, and hold at most ``n_term x (3D + 2D detections a frame) + 3D detections``
tracks (a track lives only while matched within its last n_term frames; a frame matches each
detection to at most one track and births at most one track per 3D detection). The worst frame
time is printed. The CI part runs 1,500 (3D) and 700 (2D) frames; ``-m slow`` runs 20,000 per tracker.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator

import numpy as np
import pytest

from tracking.box_models import CylindricalBoxModel
from tracking.config import load_preset
from tracking.geometry.projection import CylindricalCamera
from tracking.tracker import Tracker
from tracking.tracker2d import Tracker2D
from tracking.types import Detections2D, Detections3D, FrameInput

MAX_PEOPLE = 30
MAX_CLUTTER = 4
MAX_3D = 2 * MAX_PEOPLE + MAX_CLUTTER + 2  # every person duplicated, clutter, a touching pair
MAX_2D = 8
FEAT = 8
FINITE_3D = ("boxes", "velocities", "scores")  # boxes2d: NaN where not projectable (documented)
FINITE_2D = ("boxes2d", "scores")  # the 2D tracker's 3D boxes are NaN by design


def _spoil(rng: np.random.Generator, rows: np.ndarray, p: float) -> np.ndarray:
    """A copy with some entries NaN, +-inf, or (columns 3..5 of 3D boxes) zero or negative."""
    out = rows.copy()
    if not len(out):
        return out
    hit = rng.random(out.shape) < p
    out[hit] = rng.choice([np.nan, np.inf, -np.inf, 0.0, -1.0], int(hit.sum()))
    return out


def hostile_frames(
    seed: int, n_frames: int, box_model: CylindricalBoxModel
) -> Iterator[FrameInput]:
    """The seeded hostile stream (3D detections with 2D boxes and features, 2D-only ones)."""
    rng = np.random.default_rng(seed)
    people = rng.integers(0, MAX_PEOPLE + 1)
    xy = rng.uniform(-12, 12, (MAX_PEOPLE, 2))
    ident = rng.normal(size=(MAX_PEOPLE, FEAT))
    frame, stamp = 0, 1000.0
    for _ in range(n_frames):
        u = rng.random()
        step = 1 if u < 0.95 else int(rng.choice([2, 5, 14, 16, 50, 200, 2000]))
        frame += step
        stamp += step / 15.0
        r = rng.random()
        if r < 0.01:
            ts: float | None = stamp - rng.uniform(0, 1)  # at or before the previous stamp
        elif r < 0.015:
            ts = float("nan")
        elif r < 0.03:
            ts = None
        elif r < 0.035:
            ts = stamp + 3600.0  # a clock jump forward: a one-hour dropout
            stamp = ts
        else:
            ts = stamp
        if rng.random() < 0.02:
            people = rng.integers(0, MAX_PEOPLE + 1)
        xy += rng.normal(0, 0.1, xy.shape)
        n = int(people)
        seen = rng.random(n) > 0.2
        boxes = np.column_stack(
            [xy[:n], np.full(n, -0.2), np.tile([0.6, 0.5, 1.7], (n, 1)), rng.uniform(-3, 3, n)]
        )[seen]
        feats = ident[:n][seen] + rng.normal(0, 0.3, (int(seen.sum()), FEAT))
        dup = rng.random(len(boxes)) < 0.1  # the detector reports some people twice
        boxes = np.vstack([boxes, boxes[dup]])
        feats = np.vstack([feats, feats[dup]])
        if rng.random() < 0.3:  # two boxes whose footprints exactly touch
            c = rng.uniform(-8, 8, 2)
            pair = np.array(
                [
                    [c[0], c[1], -0.2, 0.6, 0.5, 1.7, 0.0],
                    [c[0], c[1] + 0.5, -0.2, 0.6, 0.5, 1.7, 0.0],
                ]
            )
            boxes = np.vstack([boxes, pair])
            feats = np.vstack([feats, rng.normal(size=(2, FEAT))])
        k = int(rng.integers(0, MAX_CLUTTER + 1))
        clutter = np.column_stack(
            [
                rng.uniform(-12, 12, (k, 2)),
                np.full(k, -0.2),
                rng.uniform(0.2, 1.5, (k, 3)),
                np.zeros(k),
            ]
        )
        boxes = np.vstack([boxes, clutter])
        feats = np.vstack([feats, rng.normal(size=(k, FEAT))])
        m = len(boxes)
        scores = rng.uniform(0.1, 1.0, m)
        b2 = box_model.project(boxes)[0] + rng.normal(0, 2.0, (m, 4))
        b2[rng.random(m) < 0.1] = np.nan  # no 2D box for some
        if rng.random() < 0.05:
            boxes = _spoil(rng, boxes, 0.05)
            scores = _spoil(rng, scores[:, None], 0.05)[:, 0]
            b2 = _spoil(rng, b2, 0.05)
            feats = _spoil(rng, feats, 0.01)
            flat = rng.random(m) < 0.05
            b2[flat, 2] = b2[flat, 0]  # zero-width 2D boxes
        j = int(rng.integers(0, MAX_2D + 1))
        o2 = box_model.project(
            np.column_stack(
                [
                    rng.uniform(-12, 12, (j, 2)),
                    np.full(j, -0.2),
                    np.tile([0.6, 0.5, 1.7, 0.0], (j, 1)),
                ]
            )
        )[0]
        o2s = rng.uniform(0.1, 1.0, j)
        if rng.random() < 0.05:
            o2 = _spoil(rng, o2, 0.1)
        d3 = Detections3D(boxes, scores, b2, feats, feats.copy())
        yield FrameInput(frame, d3, Detections2D(o2, o2s, rng.normal(size=(j, FEAT))), ts)


def _check_run(
    tracker: Tracker | Tracker2D, frames: Iterator[FrameInput], n_term: int, finite: tuple[str, ...]
) -> dict:
    """Step through ``frames`` checking each TrackSet (the fields ``finite`` all finite, ids
    unique), the states and the track bound; the worst frame's time."""
    bound = n_term * (MAX_3D + MAX_2D) + MAX_3D
    worst_ms, worst_frame, most = 0.0, -1, 0
    n = 0
    for fr in frames:
        t0 = time.perf_counter()
        ts = tracker.step(fr)
        ms = 1000 * (time.perf_counter() - t0)
        if ms > worst_ms:
            worst_ms, worst_frame = ms, fr.frame
        n += 1
        for name in finite:
            assert np.isfinite(getattr(ts, name)).all(), f"frame {fr.frame}: non-finite {name}"
        assert len(np.unique(ts.ids)) == len(ts.ids), f"frame {fr.frame}: an id twice"
        tr = tracker._tracks
        assert np.isfinite(tr.x).all() and np.isfinite(tr.P).all(), f"frame {fr.frame}: state"
        assert tracker.num_tracks <= bound, f"frame {fr.frame}: {tracker.num_tracks} tracks"
        most = max(most, tracker.num_tracks)
    return {"frames": n, "worst_ms": worst_ms, "worst_frame": worst_frame, "most_tracks": most}


def _jrdb_model() -> CylindricalBoxModel:
    return CylindricalBoxModel(CylindricalCamera(3760, 480, 482.924, 209.383))


def _run_3d(seed: int, n_frames: int) -> dict:
    cfg = load_preset("jrdb")
    model = _jrdb_model()
    trk = Tracker(cfg, model)
    out = _check_run(trk, hostile_frames(seed, n_frames, model), cfg.lifecycle.n_term, FINITE_3D)
    s = trk.stats
    out.update(gaps=s.gaps, bad_timestamps=s.bad_timestamps, skipped_rows_3d=s.skipped_rows_3d)
    out.update(huge_clusters=s.huge_clusters, largest_cluster=s.largest_cluster)
    assert s.gaps > 0 and s.bad_timestamps > 0 and s.skipped_rows_3d > 0  # the stream is hostile
    return out


def _run_2d(seed: int, n_frames: int) -> dict:
    cfg = load_preset("kitti_2d")
    model = _jrdb_model()  # only to make image boxes; the 2D tracker sees the 2D-only rows
    trk = Tracker2D(cfg)

    def frames() -> Iterator[FrameInput]:
        for fr in hostile_frames(seed, n_frames, model):
            b = fr.dets3d.boxes2d
            assert b is not None
            boxes = np.vstack([b, fr.dets2d.boxes])
            scores = np.concatenate([fr.dets3d.scores, fr.dets2d.scores])
            f3, f2 = fr.dets3d.features, fr.dets2d.features
            assert f3 is not None and f2 is not None
            d2 = Detections2D(boxes, scores, np.vstack([f3, f2]))
            yield FrameInput(fr.frame, dets2d=d2, timestamp=fr.timestamp)

    out = _check_run(trk, frames(), cfg.lifecycle.n_term, FINITE_2D)
    assert trk.stats.gaps > 0 and trk.stats.skipped_rows_2d > 0
    return out


@pytest.fixture(autouse=True)
def _quiet_tracker_logs():
    """Thousands of counted skips would each log a warning; the counters are checked instead."""
    loggers = [logging.getLogger(n) for n in ("tracking.tracker", "tracking.tracker2d")]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.ERROR)
    yield
    for lg, lv in zip(loggers, levels, strict=True):
        lg.setLevel(lv)


def test_hostile_stream_3d_tracker():
    r = _run_3d(0, 1500)
    print(f"\n3D tracker, 1,500 hostile frames: {r}")


def test_hostile_stream_2d_tracker():
    r = _run_2d(1, 700)
    print(f"\n2D tracker, 700 hostile frames: {r}")


@pytest.mark.slow
def test_hostile_stream_3d_tracker_20000_frames():
    """One seed in CI's slow set (about 4 minutes on a loaded 2-core machine); others by hand:
    ``_run_3d(seed, 20000)``."""
    seed = 10
    r = _run_3d(seed, 20000)
    print(f"\n3D tracker, 20,000 hostile frames (seed {seed}): {r}")


@pytest.mark.slow
def test_hostile_stream_2d_tracker_20000_frames():
    r = _run_2d(12, 20000)
    print(f"\n2D tracker, 20,000 hostile frames: {r}")
