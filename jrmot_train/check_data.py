"""``jrmot-check-data ROOT`` / ``python -m jrmot_train.check_data ROOT``: check a JRDB download.

ROOT: the download folder (holding ``train_dataset_with_activity/`` and
``test_dataset_without_labels/``), or one of those roots. Prints one report of everything
missing or wrong (``tracking.io.jrdb.check``); exit status 0 when nothing is, 1 otherwise,
2 on a bad command line.
"""

from __future__ import annotations

import argparse
import sys

from tracking.io.jrdb.check import KINDS, check_jrdb_root


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="jrmot-check-data",
        description="Check a JRDB 2019 download (folders, sequence names, frames per sensor, "
        "calibration keys, label files) and print one report of what is missing or wrong.",
    )
    p.add_argument("root", help="the download folder, or its train / test root")
    p.add_argument(
        "--expect",
        choices=KINDS,
        default=None,
        help="what ROOT must be (default: train for a single root; both for a download folder)",
    )
    p.add_argument(
        "--sequences",
        default=None,
        help="comma-separated names to check (a partial download); default all of JRDB 2019's",
    )
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    names = None
    if args.sequences:
        names = [s.strip() for s in args.sequences.split(",") if s.strip()]
    report = check_jrdb_root(args.root, expect=args.expect, sequences=names)
    print(report.format())
    return 0 if report.ok else 1


if __name__ == "__main__":
    sys.exit(main())
