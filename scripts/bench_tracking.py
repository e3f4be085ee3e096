"""Frames per second of the tracking block alone on the KITTI train split (no file I/O timed).

All detections are read and turned into tracker frames first; then each class's whole split is
tracked ``--repeats`` times in one process and the best and median rates are reported.

    python scripts/bench_tracking.py [--data ../shared/data] [--repeats 5] [--classes Car Pedestrian]

Prints one JSON line per (class, preset) and a summary line.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tracking.config import load_preset  # noqa: E402
from tracking.io.kitti.layout import KittiTrackingLayout  # noqa: E402
from tracking.runners.kitti import KittiRunnerConfig, load_kitti_sequence  # noqa: E402
from tracking.scores import ScoreCalibration  # noqa: E402
from tracking.tracker import Tracker  # noqa: E402

DEFAULT_DATA = Path(
    os.environ.get("JRMOT_SHARED_DATA", Path(__file__).resolve().parents[2] / "shared" / "data")
)


def bench_class(root: Path, cls: str, preset: str, repeats: int, overrides: dict) -> dict:
    cfg = load_preset(preset).override(overrides)
    cal = ScoreCalibration.from_config(cfg.scores, preset)  # scores calibrated on input, untimed
    seqs = [
        load_kitti_sequence(root, e.name, cls, e.n_frames, KittiRunnerConfig(), cal)
        for e in KittiTrackingLayout(root).sequences("train")
    ]
    n_frames = sum(len(f) for _, f in seqs)
    n_dets = sum(len(fr.dets3d) for _, f in seqs for fr in f)
    rates = []
    for _ in range(repeats):
        trackers = [Tracker(cfg, model) for model, _ in seqs]
        t0 = time.perf_counter()
        for trk, (_, frames) in zip(trackers, seqs, strict=True):
            for fr in frames:
                trk.step(fr)
        rates.append(n_frames / (time.perf_counter() - t0))
    return {
        "class": cls,
        "preset": preset,
        "overrides": overrides,
        "frames": n_frames,
        "detections_3d_per_frame": round(n_dets / n_frames, 2),
        "fps_best": round(max(rates), 1),
        "fps_median": round(float(np.median(rates)), 1),
        "ms_per_frame_median": round(1000.0 / float(np.median(rates)), 3),
    }


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--classes", nargs="*", default=["Car", "Pedestrian"])
    args = ap.parse_args()
    root = args.data / "kitti_tracking"
    results = []
    for cls in args.classes:
        preset = f"kitti_{cls.lower()}"
        for overrides in ({}, {"association.method": "mbest", "association.m_best": 10}):
            r = bench_class(root, cls, preset, args.repeats, overrides)
            results.append(r)
            print(json.dumps(r), flush=True)
    print(
        json.dumps(
            {
                "summary_fps_median": {
                    f"{r['class']}{'/mbest' if r['overrides'] else ''}": r["fps_median"]
                    for r in results
                },
                # a reference, not a measurement of this run: AB3DMOT 61f3bd7's track() on the
                # same detections, timed side by side on this kind of machine on 2026-12-17
                # (median frames/s; README "Tracking speed"); rerun a peer here to compare
                "ab3dmot_fps_reference_2026_12_17": {"Car": 67.7, "Pedestrian": 416.9},
                "python": platform.python_version(),
                "numpy": np.__version__,
            }
        )
    )


if __name__ == "__main__":
    main()
