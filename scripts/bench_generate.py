"""How fast the sample set generates, and what it holds. Prints one JSON object.

    python scripts/bench_generate.py [--sequences 6 --frames 60 --width 1128] [--out DIR]

Times the whole ``generate_sample_set`` (files included, one process, cv2 on one thread), then
one sequence's stages in memory, and summarises the written labels (people per frame, LiDAR
returns per person by distance, occlusion levels).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from datamodules.sample import SampleSetConfig, generate_sample_set  # noqa: E402
from datamodules.sample.labels import frame_labels_2d  # noqa: E402
from datamodules.sample.lidar import scan  # noqa: E402
from datamodules.sample.people import people_primitives  # noqa: E402
from datamodules.sample.raycast import cast_fan  # noqa: E402
from datamodules.sample.render import NoiseBank, finish_image, shade_fan  # noqa: E402
from datamodules.sample.rig import (  # noqa: E402
    JRDB_LIDARS,
    base_to_world,
    panorama_fan,
    stitched_camera,
)
from datamodules.sample.scene import Primitives  # noqa: E402
from datamodules.sample.sequence import sequence_rng, simulate_sequence  # noqa: E402
from tracking.io.jrdb import OCCLUSION_LEVELS, JRDBDataset  # noqa: E402


def stage_times(cfg: SampleSetConfig) -> dict:
    """ms per frame of each stage on sequence 0, in memory."""
    rng = sequence_rng(cfg.seed, 0)
    t = time.perf_counter()
    sim = simulate_sequence(rng, cfg)
    sim_ms = (time.perf_counter() - t) * 1e3 / cfg.frames
    cam = stitched_camera(cfg)
    noise = NoiseBank(rng, (cam.height, cam.width, 3), sim.scene.lighting.noise_sigma)
    acc = dict.fromkeys(("cast_panorama", "shade", "camera_look", "lidar_both", "labels_2d"), 0.0)
    for k, state in enumerate(sim.crowd.frames):
        looks = [sim.crowd.looks[int(i)] for i in state.ids]
        prims = Primitives.concat(
            [
                sim.scene.static,
                people_primitives(
                    state.ids, looks, state.xy, state.heading, state.leg_phase, state.speed
                ),
            ]
        )
        wb = base_to_world(sim.crowd.robot[k], cfg.base_height)
        o, az, sl = panorama_fan(cam, wb)
        t0 = time.perf_counter()
        hits = cast_fan(prims, sim.scene.room, o, az, sl, silhouettes=True)
        t1 = time.perf_counter()
        rad = shade_fan(sim.scene.room, prims, hits, o, az, sl, sim.scene.lighting)
        t2 = time.perf_counter()
        finish_image(rad, sim.scene.lighting, rng, noise)
        t3 = time.perf_counter()
        for m in JRDB_LIDARS:
            scan(rng, cfg, sim.scene, prims, m, wb)
        t4 = time.perf_counter()
        centres = np.c_[state.xy, np.zeros(len(state.ids))]
        frame_labels_2d(cam, hits, prims, state.ids, wb.inverse().apply(centres), 4,
                        cfg.occlusion_thresholds, np.ones(len(state.ids), bool))  # fmt: skip
        t5 = time.perf_counter()
        for key, dt in zip(acc, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4), strict=True):
            acc[key] += dt
    out = {k: round(v * 1e3 / cfg.frames, 2) for k, v in acc.items()}
    out["simulation"] = round(sim_ms, 2)
    return out


def label_stats(root: Path) -> dict:
    ds = JRDBDataset(root)
    people, n2, n3 = [], [], []
    pts_by_dist: dict[str, list[int]] = {"0-5m": [], "5-10m": [], "10-15m": [], "15-25m": []}
    occ = np.zeros(len(OCCLUSION_LEVELS), int)
    scan_points = []
    for name in ds.sequences():
        seq = ds.sequence(name)
        l3, l2 = seq.labels_3d(), seq.labels_2d()
        for f in seq.frame_ids:
            n3.append(len(l3[f]))
            n2.append(len(l2[f]))
            people.append(len(set(l3[f].track_id) | set(l2[f].track_id)))
            d = np.hypot(l3[f].boxes[:, 0], l3[f].boxes[:, 1])
            for key, lo, hi in (
                ("0-5m", 0, 5),
                ("5-10m", 5, 10),
                ("10-15m", 10, 15),
                ("15-25m", 15, 25),
            ):
                pts_by_dist[key] += l3[f].num_points[(d >= lo) & (d < hi)].tolist()
            occ += np.bincount(l2[f].occlusion, minlength=len(OCCLUSION_LEVELS))
        scan_points.append(len(seq.pointcloud(0, "upper")))
        scan_points.append(len(seq.pointcloud(0, "lower")))
    size = sum(p.stat().st_size for p in root.rglob("*") if p.is_file())
    return {
        "people_per_frame_mean": round(float(np.mean(people)), 2),
        "labels_3d_per_frame_mean": round(float(np.mean(n3)), 2),
        "labels_2d_per_frame_mean": round(float(np.mean(n2)), 2),
        "lidar_points_per_person_median_by_distance": {
            k: (int(np.median(v)) if v else None) for k, v in pts_by_dist.items()
        },
        "labels_3d_by_distance": {k: len(v) for k, v in pts_by_dist.items()},
        "occlusion_levels_2d": dict(zip(OCCLUSION_LEVELS, occ.tolist(), strict=True)),
        "points_per_scan_mean": int(np.mean(scan_points)),
        "bytes_total": size,
        "kbytes_per_frame": round(size / 1024 / max(len(people), 1), 1),
    }


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--sequences", type=int, default=6)
    p.add_argument("--frames", type=int, default=60)
    p.add_argument("--width", type=int, default=1128)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=None, help="default: a temporary folder")
    args = p.parse_args()
    cv2.setNumThreads(1)
    cfg = SampleSetConfig(
        sequences=args.sequences, frames=args.frames, width=args.width, seed=args.seed
    )
    with tempfile.TemporaryDirectory() as tmp:
        root = args.out or Path(tmp) / "sample_jrdb"
        t = time.perf_counter()
        summary = generate_sample_set(root, cfg, overwrite=args.out is not None)
        wall = time.perf_counter() - t
        result = {
            "config": {"sequences": cfg.sequences, "frames": cfg.frames, "width": cfg.width,
                       "height": cfg.height, "lidar_azimuth_step_deg": cfg.lidar_azimuth_step_deg},
            "frames_total": summary["frames"],
            "seconds_total": round(wall, 2),
            "frames_per_s_with_files": round(summary["frames"] / wall, 2),
            "ms_per_frame_by_stage": stage_times(SampleSetConfig(frames=args.frames, width=args.width, seed=args.seed)),
            **label_stats(root),
        }  # fmt: skip
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
