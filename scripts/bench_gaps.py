"""Worst-frame time of the tracking block after a dropout: the frame-cost bound and the gap horizon.

A generated crowd (``scripts/bench_crowd.py``'s scene: N walkers in front of a KITTI camera,
10 Hz, timestamps frame / 10 s) is tracked for ``--before`` frames; then ``gap`` frames are
missing (the sensor delivered nothing: the next frame's index and timestamp jump) and
``--after`` frames follow. For each gap the JSON line gives the worst and median frame time
after the gap (over ``--repeats`` runs: the worst run's and each run's worst), the worst frame
before it, the largest round-1 cluster and whether the gap ended the tracks
(``lifecycle.max_gap_s``) or a cluster fell back to ``association.huge_cluster_m_best``.

    python scripts/bench_gaps.py [--people 200] [--gaps 1 10 100 1000] [--repeats 3]
        [--old] (also the behaviour before: no horizon, no cluster bound; slow: minutes)

Prints one JSON line per (gap, config) and a summary line with the machine's load average.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_crowd import crowd_scene, kitti_camera  # noqa: E402

from tracking.config import TrackerConfig, load_preset  # noqa: E402
from tracking.tracker import Tracker  # noqa: E402
from tracking.types import FrameInput  # noqa: E402

PERIOD_S = 0.1  # bench_crowd's scene is 10 Hz


def gap_scene(people: int, before: int, gap: int, after: int, seed: int) -> list[FrameInput]:
    """``before`` frames, ``gap - 1`` missing ones, ``after`` frames (gap 1: no frame missing);
    each frame stamped frame x 0.1 s. The people keep walking through the gap."""
    model = kitti_camera()
    frames = crowd_scene(people, before + gap - 1 + after, np.random.default_rng(seed), model)
    kept = frames[:before] + frames[before + gap - 1 :]
    for fr in kept:
        fr.timestamp = fr.frame * PERIOD_S
    return kept


def run_once(cfg: TrackerConfig, scene: list[FrameInput], before: int) -> dict:
    trk = Tracker(cfg, kitti_camera())
    ms = []
    for fr in scene:
        t0 = time.perf_counter()
        trk.step(fr)
        ms.append(1000 * (time.perf_counter() - t0))
    return {
        "worst_ms_before": max(ms[1:before]),
        "worst_ms_after": max(ms[before:]),
        "median_ms_after": float(np.median(ms[before:])),
        "largest_cluster": trk.stats.largest_cluster,
        "tracks_ended_by_gap": trk.stats.ended_by_gap,
        "huge_clusters": trk.stats.huge_clusters,
        "tracks_at_end": trk.num_tracks,
    }


def bench(cfg: TrackerConfig, label: str, gap: int, args: argparse.Namespace) -> dict:
    scene = gap_scene(args.people, args.before, gap, args.after, args.seed)
    runs = [run_once(cfg, scene, args.before) for _ in range(args.repeats)]
    worst = [r["worst_ms_after"] for r in runs]
    return {
        "gap_frames": gap,
        "gap_s": round(gap * PERIOD_S, 3),
        "config": label,
        "people": args.people,
        "worst_frame_ms_after_gap": round(max(worst), 2),
        "worst_frame_ms_after_gap_per_run": [round(w, 2) for w in worst],
        "median_frame_ms_after_gap": round(
            float(np.median([r["median_ms_after"] for r in runs])), 2
        ),
        "worst_frame_ms_before_gap": round(max(r["worst_ms_before"] for r in runs), 2),
        **{k: runs[-1][k] for k in ("largest_cluster", "tracks_ended_by_gap", "huge_clusters")},
        "loadavg_1m": round(os.getloadavg()[0], 2),
    }


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--people", type=int, default=200)
    ap.add_argument("--gaps", type=int, nargs="*", default=[1, 10, 100, 1000])
    ap.add_argument("--before", type=int, default=30)
    ap.add_argument("--after", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--preset", default="kitti_pedestrian")
    ap.add_argument("--old", action="store_true", help="also without horizon and cluster bound")
    args = ap.parse_args()
    if min(args.gaps) < 1:
        ap.error("--gaps: each gap is at least 1 frame (1: no frame missing)")
    cfg = load_preset(args.preset)
    configs = [("default", cfg)]
    if args.old:
        old = cfg.override({"lifecycle.max_gap_s": None, "association.huge_cluster_tracks": 10**9})
        configs.append(("old: no max_gap_s, no huge_cluster bound", old))
    load0 = os.getloadavg()
    worst: dict = {}
    for gap in args.gaps:
        for label, c in configs:
            r = bench(c, label, gap, args)
            worst.setdefault(label, {})[gap] = r["worst_frame_ms_after_gap"]
            print(json.dumps(r), flush=True)
    print(
        json.dumps(
            {
                "summary_worst_frame_ms_after_gap": worst,
                "goal_ms": 50,
                "preset": args.preset,
                "huge_cluster_tracks": cfg.association.huge_cluster_tracks,
                "huge_cluster_m_best": cfg.association.huge_cluster_m_best,
                "max_gap_s": cfg.lifecycle.max_gap_s,
                "loadavg_start": [round(v, 2) for v in load0],
                "loadavg_end": [round(v, 2) for v in os.getloadavg()],
                "cpus": os.cpu_count(),
            }
        )
    )


if __name__ == "__main__":
    main()
