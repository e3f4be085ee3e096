"""Crowd scaling of the tracking block: ms per frame for exact and m-best JPDA.

Generated scenes: N pedestrians walking 6-36 m in front of a KITTI camera (close enough that
gates overlap and clusters form), noisy 3D detections with their projected 2D boxes, missed
detections and clutter, 120 frames; two of the people stand with exactly touching footprints.

    python scripts/bench_crowd.py [--sizes 10 50 100 200] [--frames 120] [--seed 0]

Prints one JSON line per (size, method) and a summary line.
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

from tracking.box_models import PinholeBoxModel  # noqa: E402
from tracking.config import load_preset  # noqa: E402
from tracking.geometry.boxes import KITTI_CAM_TO_GROUND  # noqa: E402
from tracking.geometry.projection import PinholeCamera  # noqa: E402
from tracking.geometry.transforms import RigidTransform  # noqa: E402
from tracking.tracker import Tracker  # noqa: E402
from tracking.types import Detections2D, Detections3D, FrameInput  # noqa: E402

KITTI_P2 = np.array(
    [
        [721.5377, 0.0, 609.5593, 44.85728],
        [0.0, 721.5377, 172.854, 0.2163791],
        [0, 0, 1, 0.002745884],
    ]
)
PED_SIZE = np.array([0.8, 0.6, 1.7])  # l, w, h metres


def kitti_camera() -> PinholeBoxModel:
    cam = PinholeCamera(KITTI_P2, 1242, 375, RigidTransform(KITTI_CAM_TO_GROUND.T, np.zeros(3)))
    return PinholeBoxModel(cam)


def crowd_scene(
    n: int, frames: int, rng: np.random.Generator, model: PinholeBoxModel
) -> list[FrameInput]:
    """Frames of N walkers in the KITTI ground frame (x forward 6-36 m, y within the view)."""
    dt = 0.1
    x = rng.uniform(6.0, 36.0, n)
    y = rng.uniform(-0.7, 0.7, n) * x
    heading = rng.uniform(-np.pi, np.pi, n)
    speed = rng.uniform(0.5, 1.8, n)
    if n >= 2:  # two people whose footprints exactly touch (edge to edge), standing still
        x[:2] = 12.0
        y[0], y[1] = 0.0, PED_SIZE[1]
        heading[:2] = 0.0
        speed[:2] = 0.0
    out = []
    for f in range(frames):
        vx, vy = speed * np.cos(heading), speed * np.sin(heading)
        x, y = x + vx * dt, y + vy * dt
        # turn back at the borders of the region
        bounce = (x < 6) | (x > 36) | (np.abs(y) > 0.7 * x)
        heading = np.where(bounce, heading + np.pi, heading + rng.normal(0, 0.05, n))
        boxes = np.column_stack([x, y, np.full(n, -0.8), np.tile(PED_SIZE, (n, 1)), heading])
        seen = rng.random(n) > 0.1
        det = boxes[seen].copy()
        det[:, :3] += rng.normal(0, 0.12, (len(det), 3))
        det[:, 3:6] *= rng.uniform(0.9, 1.1, (len(det), 3))
        det[:, 6] += rng.normal(0, 0.2, len(det))
        if n >= 2:
            det[:2] = boxes[:2]  # exact touching footprints reach the tracker unperturbed
        n_fp = rng.poisson(0.05 * n)
        fx = rng.uniform(6, 36, n_fp)
        fp = np.column_stack(
            [
                fx,
                rng.uniform(-0.7, 0.7, n_fp) * fx,
                np.full(n_fp, -0.8),
                np.tile(PED_SIZE, (n_fp, 1)),
                rng.uniform(-3, 3, n_fp),
            ]
        )
        det = np.concatenate([det, fp])
        score = np.concatenate([rng.uniform(1, 6, len(det) - n_fp), rng.uniform(-1, 2, n_fp)])
        b2d, ok = model.project(det)
        b2d = b2d + rng.normal(0, 3.0, b2d.shape)
        b2d[~ok] = np.nan
        out.append(FrameInput(f, Detections3D(det, score, b2d), Detections2D()))
    return out


def bench(n: int, frames: int, method: str, seed: int, repeats: int) -> dict:
    model = kitti_camera()
    scene = crowd_scene(n, frames, np.random.default_rng(seed), model)
    cfg = load_preset(
        "kitti_pedestrian"
        if (Path(__file__).resolve().parents[1] / "tracking/presets/kitti_pedestrian.yaml").exists()
        else "kitti"
    )
    if method == "exact":
        cfg = cfg.override({"association.method": "auto", "association.exact_max_tracks": 6})
    else:
        cfg = cfg.override({"association.method": "mbest", "association.m_best": 10})
    times = []
    for _ in range(repeats):
        trk = Tracker(cfg, model)
        t0 = time.perf_counter()
        for fr in scene:
            trk.step(fr)
        times.append(time.perf_counter() - t0)
    best = min(times)
    return {
        "people": n,
        "method": method,
        "frames": frames,
        "ms_per_frame": round(1000 * best / frames, 3),
        "ms_per_frame_median": round(1000 * float(np.median(times)) / frames, 3),
        "tracks_at_end": trk.num_tracks,
        "multi_track_clusters_per_frame": round(trk.stats.multi_track_clusters / frames, 2),
        "largest_cluster": trk.stats.largest_cluster,
    }


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--sizes", type=int, nargs="*", default=[10, 50, 100, 200])
    ap.add_argument("--frames", type=int, default=120)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    summary: dict = {}
    for n in args.sizes:
        for method in ("exact", "mbest"):
            r = bench(n, args.frames, method, args.seed, args.repeats)
            summary.setdefault(method, {})[n] = r["ms_per_frame"]
            print(json.dumps(r), flush=True)
    print(
        json.dumps(
            {
                "summary_ms_per_frame": summary,
                "ab3dmot_ms_per_frame": {"10": 16, "50": 275, "100": 1160, "200": 4400},
            }
        )
    )


if __name__ == "__main__":
    main()
