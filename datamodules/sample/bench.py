"""The benchmark split of the generated set: fixed sequences, fixed by seed, written by one command.

    python -m datamodules.sample.bench --out data/bench_jrdb              # preset "bench"
    python -m datamodules.sample.bench --out /tmp/tiny --preset tiny      # smoke-test size

Unlike ``jrmot-generate`` (one config, ranges sampled per sequence), every sequence here has its
own *profile*: crowd size, groups, standing people and ego-motion chosen so that the test and val
splits each span sparse to crowded (40+ people) scenes, with and without a moving robot. The
splits are fixed by the profile table (no shuffle), so a sequence's split never changes when the
table grows. Sequence ``i`` is drawn from ``SeedSequence([seed, i])`` with its profile applied to
the preset's base config, so the same seed writes the same bytes.

Preset "bench": 8 test + 4 val + 6 train sequences of 200 frames at JRDB's real resolution
(3760 x 480 panorama, two 16-beam scans at 0.2 degree azimuth steps).
Preset "tiny": 2 train + 1 val + 2 test sequences of 12 frames at the demo's 1128 px width.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from datamodules.sample.config import SampleSetConfig
from datamodules.sample.generate import (
    FIRST_TIMESTAMP,
    SampleSetError,
    calibration_for,
    check_out_dir,
    labels2d_of,
    labels3d_of,
    write_frame,
)
from datamodules.sample.sequence import render_frames, sequence_rng, simulate_sequence
from tracking.io.jrdb import (
    JRDBDataset,
    write_image_timestamps,
    write_jrdb_calibration,
    write_labels_2d,
    write_labels_3d,
)

log = logging.getLogger(__name__)

DEFAULT_SEED = 2026
SPLITS = ("train", "val", "test")


@dataclass(frozen=True)
class Profile:
    """One sequence of the benchmark: its split and the SampleSetConfig fields it overrides."""

    split: str
    overrides: dict[str, Any]

    def config(self, base: SampleSetConfig) -> SampleSetConfig:
        kw: dict[str, Any] = {
            k: tuple(v) if isinstance(v, list) else v for k, v in self.overrides.items()
        }
        return dataclasses.replace(base, **kw)


def _crowd(walkers, groups=(0, 1), standing=(0, 2), spawn=0.4, ego=False) -> dict[str, Any]:
    return {
        "walkers": tuple(walkers),
        "groups": tuple(groups),
        "standing": tuple(standing),
        "spawn_rate": spawn,
        "ego_motion": ego,
    }


# Crowd sizes at frame 0 are walkers + groups x (2..4) + standing; doors add ~0.4 people/s.
# Dense scenes get a lower spawn rate so the room does not overfill over 200 frames.
_TEST = [
    _crowd((2, 3), (0, 0), (0, 1)),  # a few people
    _crowd((5, 7), (1, 1), (0, 1)),
    _crowd((9, 11), (1, 2), (1, 2), ego=True),
    _crowd((14, 16), (1, 2), (1, 2)),
    _crowd((19, 22), (2, 3), (1, 3), spawn=0.3),
    _crowd((25, 28), (2, 3), (1, 3), spawn=0.3, ego=True),
    _crowd((30, 33), (3, 4), (2, 3), spawn=0.2),  # ~40 people
    _crowd((34, 38), (3, 4), (2, 3), spawn=0.2, ego=True),  # 45+ people, moving robot
]
_VAL = [
    _crowd((2, 4), (0, 1), (0, 1)),  # a few people
    _crowd((12, 14), (1, 2), (1, 2), ego=True),
    _crowd((22, 25), (2, 3), (1, 2), spawn=0.3),
    _crowd((32, 35), (3, 4), (2, 3), spawn=0.2, ego=True),
]
_TRAIN = [
    _crowd((3, 5), (0, 1), (0, 1)),
    _crowd((7, 9), (1, 2), (0, 2), ego=True),
    _crowd((11, 13), (1, 2), (1, 2)),
    _crowd((17, 20), (2, 3), (1, 2), spawn=0.3, ego=True),
    _crowd((24, 27), (2, 3), (1, 3), spawn=0.3),
    _crowd((31, 34), (3, 4), (2, 3), spawn=0.2),
]

PRESETS: dict[str, tuple[SampleSetConfig, list[Profile]]] = {
    "bench": (
        SampleSetConfig(
            frames=200,
            width=3760,  # JRDB's stitched panorama, 3760 x 480
            lidar_azimuth_step_deg=0.2,  # a real VLP-16 at 10 Hz
            name_prefix="bench",
        ),
        [Profile("test", o) for o in _TEST]
        + [Profile("val", o) for o in _VAL]
        + [Profile("train", o) for o in _TRAIN],
    ),
    "tiny": (
        SampleSetConfig(frames=12, width=1128, name_prefix="tiny"),
        [Profile("test", _TEST[1]), Profile("test", _TEST[5])]
        + [Profile("val", _VAL[1])]
        + [Profile("train", _TRAIN[1]), Profile("train", _TRAIN[3])],
    ),
}


def sequence_names(prefix: str, profiles: list[Profile]) -> list[str]:
    return [f"{prefix}-{i:03d}_0" for i in range(len(profiles))]


def bench_splits(preset: str = "bench") -> dict[str, list[str]]:
    """{"train", "val", "test"} sequence names of ``preset`` (fixed by the profile table)."""
    base, profiles = _preset(preset)
    names = sequence_names(base.name_prefix, profiles)
    return {s: [n for n, p in zip(names, profiles, strict=True) if p.split == s] for s in SPLITS}


def _preset(name: str) -> tuple[SampleSetConfig, list[Profile]]:
    if name not in PRESETS:
        raise SampleSetError(f"unknown bench preset {name!r}; known: {sorted(PRESETS)}")
    return PRESETS[name]


def _write_sequence(out_dir: Path, i: int, seq: str, cfg: SampleSetConfig, split: str) -> dict:
    """Simulate, render and write sequence ``i`` (its images, scans, labels, timestamps)."""
    t_seq = time.perf_counter()
    ds = JRDBDataset(out_dir)
    rng = sequence_rng(cfg.seed, i)
    sim = simulate_sequence(rng, cfg)
    labels3d, labels2d, stamps = {}, {}, {}
    n3 = people_max = 0
    for frame in render_frames(rng, cfg, sim, t0=FIRST_TIMESTAMP + 3600.0 * i):
        write_frame(ds, seq, frame, cfg.jpeg_quality)
        labels3d[frame.index] = labels3d_of(frame)
        labels2d[frame.index] = labels2d_of(frame)
        stamps[frame.index] = frame.timestamp
        n3 += len(frame.labels_3d.ids)
        people_max = max(people_max, len(frame.labels_3d.ids))
    write_labels_3d(ds.labels_3d_path(seq), labels3d)
    write_labels_2d(ds.labels_2d_path(seq), labels2d)
    write_image_timestamps(ds.timestamps_path(seq), seq, stamps)
    info = {
        "split": split,
        "frames": cfg.frames,
        "people": len(sim.crowd.looks),
        "labels_3d_per_frame": round(n3 / cfg.frames, 2),
        "labels_3d_max": people_max,
        "ego_motion": cfg.ego_motion,
        "seconds": round(time.perf_counter() - t_seq, 1),
    }
    log.info("%s: %s", seq, info)
    return info


def generate_bench_set(
    out_dir: Path,
    preset: str = "bench",
    seed: int = DEFAULT_SEED,
    *,
    frames: int | None = None,
    overwrite: bool = False,
    workers: int = 1,
) -> dict:
    """Write ``preset``'s sequences under ``out_dir`` (JRDB layout + splits.json, generator.json).

    ``frames`` shortens every sequence (for quick looks; the benchmark uses the preset's);
    ``workers`` > 1 writes sequences in that many processes (the same bytes).
    Returns {"root", "preset", "seed", "splits", "sequences": {name: {...}}, "seconds"}.
    """
    base, profiles = _preset(preset)
    base = dataclasses.replace(base, seed=int(seed), sequences=len(profiles))
    if frames is not None:
        base = dataclasses.replace(base, frames=int(frames))
    configs = [p.config(base) for p in profiles]
    for c in configs:
        c.validate()
    out_dir = Path(out_dir)
    check_out_dir(out_dir, overwrite)
    out_dir.mkdir(parents=True, exist_ok=True)
    ds = JRDBDataset(out_dir)
    names = sequence_names(base.name_prefix, profiles)
    splits = bench_splits(preset)
    write_jrdb_calibration(ds.calibration_dir, calibration_for(base))
    summary: dict = {"root": str(out_dir), "preset": preset, "seed": int(seed), "splits": splits}
    start = time.perf_counter()
    jobs = [
        (out_dir, i, seq, cfg, prof.split)
        for i, (seq, cfg, prof) in enumerate(zip(names, configs, profiles, strict=True))
    ]
    if workers > 1:
        from concurrent.futures import ProcessPoolExecutor

        # sequences are independent (own rng, own files): same bytes in any order
        with ProcessPoolExecutor(max_workers=workers) as pool:
            done = list(pool.map(_write_sequence, *zip(*jobs, strict=True)))
    else:
        done = [_write_sequence(*job) for job in jobs]
    summary["sequences"] = dict(zip(names, done, strict=True))
    (out_dir / "splits.json").write_text(json.dumps(splits, indent=1) + "\n", encoding="utf-8")
    # generator.json: the base config (SampleSetConfig.from_dict reads it) with the per-sequence
    # profiles in ``extra``, so the folder says how it was made
    meta = dataclasses.replace(
        base,
        extra={
            "bench_preset": preset,
            "profiles": {n: p.overrides for n, p in zip(names, profiles, strict=True)},
        },
    )
    (out_dir / "generator.json").write_text(
        json.dumps(meta.to_dict(), indent=1, sort_keys=True) + "\n", encoding="utf-8"
    )
    summary["seconds"] = round(time.perf_counter() - start, 1)
    return summary


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m datamodules.sample.bench",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--out", type=Path, required=True, help="output root")
    p.add_argument("--preset", default="bench", choices=sorted(PRESETS))
    p.add_argument(
        "--seed", type=int, default=DEFAULT_SEED, help="root seed (same seed, same bytes)"
    )
    p.add_argument(
        "--frames", type=int, default=None, help="shorten every sequence (not the benchmark)"
    )
    p.add_argument("--overwrite", action="store_true", help="write into a non-empty foreign folder")
    p.add_argument("--jobs", type=int, default=1, help="sequences written in parallel processes")
    p.add_argument("--quiet", action="store_true")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.WARNING if args.quiet else logging.INFO, format="%(message)s")
    try:
        summary = generate_bench_set(
            args.out,
            args.preset,
            args.seed,
            frames=args.frames,
            overwrite=args.overwrite,
            workers=args.jobs,
        )
    except (SampleSetError, ValueError) as exc:
        print(f"bench: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
