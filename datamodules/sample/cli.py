"""``jrmot-generate`` / ``python -m datamodules.sample.cli``: write the generated JRDB-format set.

python -m datamodules.sample.cli --out data/sample_jrdb --sequences 6 --frames 60 --seed 0 --width 1128
python -m datamodules.sample.cli --layout jrdb-download --out /tmp/jrdb_twin   # a JRDB download twin
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import sys
from pathlib import Path
from typing import Any

from datamodules.sample.config import SampleSetConfig
from datamodules.sample.generate import (
    DOWNLOAD_TEST_SEQUENCES,
    DOWNLOAD_TRAIN_SEQUENCES,
    SampleSetError,
    download_config,
    generate_jrdb_download,
    generate_sample_set,
)

DEFAULT_OUT = Path("data/sample_jrdb")
LAYOUTS = ("sample", "jrdb-download")


def build_parser() -> argparse.ArgumentParser:
    d, t = SampleSetConfig(), download_config()
    p = argparse.ArgumentParser(
        prog="jrmot-generate",
        description="Generate people walking in a room, seen by JRDB's panorama and two "
        "Velodynes, written in JRDB's layout with labels, splits.json and generator.json "
        "(--layout jrdb-download: a small twin of the JRDB 2019 download instead).",
    )
    p.add_argument(
        "--layout",
        choices=LAYOUTS,
        default="sample",
        help="sample: one root with splits.json (default). jrdb-download: the JRDB 2019 "
        "download's two roots, train_dataset_with_activity/ (labels) and "
        "test_dataset_without_labels/ (no labels), with official sequence names (train "
        f"{', '.join(DOWNLOAD_TRAIN_SEQUENCES)}; test {', '.join(DOWNLOAD_TEST_SEQUENCES)}), "
        "per-camera images, no splits.json; defaults there: "
        f"--frames {t.frames} --width {t.width}, small crowds",
    )
    p.add_argument(
        "--out", type=Path, default=DEFAULT_OUT, help=f"output root (default {DEFAULT_OUT})"
    )
    p.add_argument(
        "--sequences", type=int, default=None,
        help=f"number of sequences (default {d.sequences}; jrdb-download: the names decide)",
    )  # fmt: skip
    p.add_argument(
        "--frames", type=int, default=None,
        help=f"frames per sequence, 15 fps (default {d.frames}; jrdb-download {t.frames})",
    )  # fmt: skip
    p.add_argument("--seed", type=int, default=d.seed, help="root seed (same seed, same bytes)")
    p.add_argument(
        "--width", type=int, default=None,
        help=f"panorama width, even (default {d.width}; jrdb-download {t.width}, JRDB's)",
    )  # fmt: skip
    p.add_argument(
        "--azimuth-step", type=float, default=d.lidar_azimuth_step_deg,
        help="LiDAR azimuth resolution in degrees (real VLP-16 ~0.2)",
    )  # fmt: skip
    p.add_argument("--ego-motion", action="store_true", help="drive the robot through the room")
    p.add_argument(
        "--set", action="append", default=[], metavar="FIELD=JSON",
        help="any other SampleSetConfig field, e.g. --set 'walkers=[10,14]' --set spawn_rate=0.8",
    )  # fmt: skip
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="remove the generated set already in --out first (a folder the generator did not "
        "write is never removed)",
    )
    p.add_argument("--preview", type=Path, default=None, help="also write a PNG of one frame")
    p.add_argument("--quiet", action="store_true", help="print only the JSON summary")
    return p


def config_from_args(args: argparse.Namespace) -> SampleSetConfig:
    base = download_config() if args.layout == "jrdb-download" else SampleSetConfig()
    given = {
        k: v
        for k, v in (("sequences", args.sequences), ("frames", args.frames), ("width", args.width))
        if v is not None
    }
    cfg = dataclasses.replace(
        base, seed=args.seed, lidar_azimuth_step_deg=args.azimuth_step,
        ego_motion=args.ego_motion, **given,
    )  # fmt: skip
    extra: dict[str, Any] = {}
    names = {f.name for f in dataclasses.fields(SampleSetConfig)}
    for item in args.set:
        key, sep, raw = item.partition("=")
        if not sep or key not in names:
            raise SampleSetError(
                f"--set {item!r}: expected FIELD=JSON with FIELD one of {sorted(names)}"
            )
        try:
            value = json.loads(raw)
        except json.JSONDecodeError:
            value = raw  # a bare string, e.g. --set name_prefix=hall
        extra[key] = tuple(value) if isinstance(value, list) else value
    return dataclasses.replace(cfg, **extra)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.WARNING if args.quiet else logging.INFO, format="%(message)s")
    try:
        cfg = config_from_args(args)
        if args.layout == "jrdb-download":
            if args.preview is not None or args.sequences is not None:
                raise SampleSetError("--layout jrdb-download takes no --preview or --sequences")
            summary = generate_jrdb_download(args.out, cfg, overwrite=args.overwrite)
        else:
            summary = generate_sample_set(
                args.out, cfg, overwrite=args.overwrite, preview=args.preview
            )
    except (SampleSetError, ValueError) as exc:
        print(f"jrmot-generate: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
