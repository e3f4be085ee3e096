"""``jrmot-track``: the JRMOT tracking block over precomputed detections (or raw sensor data).

    jrmot-track kitti --root ../shared/data/kitti_tracking --out runs/kitti [--classes Car Pedestrian]
    jrmot-track npz   --detections DIR_OR_FILES --out runs/npz [--jrdb-calib CALIB_DIR]
    jrmot-track jrdb  --detections DIR (JRDB 3D label JSON per sequence) --out runs/jrdb [--jrdb-calib DIR]
    jrmot-track raw   ...   (the detection block + tracker on raw JRDB-format data: ``track_raw.py``)

kitti: the folder layout of the KITTI tracking root as it is (``calib/``,
``detections_2d_rrc/<Class>/``, ``detections_3d_pointrcnn/<Class>/``, ``seqmaps/<split>.seqmap``);
writes ``OUT/SSSS.txt`` per sequence (all classes in one file), ready for ``jrmot-eval`` and
trackeval. npz / jrdb write ``OUT/tracks/<seq>.npz`` and ``OUT/{jrdb,kitti}/<seq>.txt``.
Tracker settings: ``--preset`` (``tracking/presets``) and ``--set key=value`` overrides.
Bad detection lines/rows are skipped, counted, named in one warning and in ``OUT/summary.json``;
``--strict`` makes any skip an error. Bad input ends with one ``jrmot-track: error: ...`` line
and exit status 2.

Every mode writes OUT whole or not at all: the run is staged in a folder beside OUT and swapped
in once it succeeds, with ``OUT/run_manifest.json`` (command line, settings, preset, bundle
sha256, versions, times). A failed run leaves OUT as it was (partial results stay in the
staging folder, which the log names); a non-empty OUT that is not an earlier jrmot-track output
is refused before anything runs (``tracking/pipeline/output_dir.py``).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from tracking.config import ConfigError, parse_overrides

log = logging.getLogger("jrmot.track")


def _tracker_args(p: argparse.ArgumentParser, default_preset: str | None) -> None:
    p.add_argument("--preset", default=default_preset, help="tracker preset name or YAML path")
    p.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="config override (repeat)"
    )
    p.add_argument(
        "--strict",
        action="store_true",
        help="make any skip an error: a bad detection line/row stops the run (default: skip it, "
        "count it, warn, and list it in OUT/summary.json)",
    )


def build_parser() -> argparse.ArgumentParser:
    from tracking.pipeline.output_dir import OUT_HELP

    ap = argparse.ArgumentParser(
        prog="jrmot-track",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = ap.add_subparsers(dest="command", required=True)

    k = sub.add_parser("kitti", help="PointRCNN 3D + RRC 2D detections of a KITTI tracking root")
    k.add_argument(
        "--root",
        type=Path,
        required=True,
        help="KITTI tracking root (calib/, detections_*/, seqmaps/)",
    )
    k.add_argument("--out", type=Path, required=True, help=OUT_HELP)
    k.add_argument("--classes", nargs="+", default=["Car", "Pedestrian"])
    k.add_argument("--split", default="train", help="seqmaps/<split>.seqmap")
    k.add_argument("--sequences", nargs="*", default=None)
    k.add_argument("--no-rrc", action="store_true", help="3D detections only")
    k.add_argument(
        "--protocol", choices=["2d", "3d"], default="2d",
        help="default presets: kitti_<class> (KITTI 2D / HOTA) or kitti_<class>_3d (AB3DMOT 3D)",
    )  # fmt: skip
    k.add_argument(
        "--mode", choices=["fusion", "2d"], default="fusion", help="2d: RRC-only pixel tracker"
    )
    k.add_argument(
        "--fit-scores", metavar="DETECTOR", default=None,
        help="fit a score calibration (quantiles, no labels) on the 3D detection files of "
        "--split for each class, write OUT/scores.yaml naming DETECTOR, and exit",
    )  # fmt: skip
    k.add_argument(
        "--scores", type=Path, default=None,
        help="score calibration YAML ({class: {detector, quantiles}}, from --fit-scores): "
        "replaces the preset's scores section for the detector these files come from",
    )  # fmt: skip
    _tracker_args(k, None)

    n = sub.add_parser(
        "npz", help="the project's NPZ detection files (see tracking/runners/npz.py)"
    )
    n.add_argument(
        "--detections", type=Path, nargs="+", required=True, help="NPZ files or folders of them"
    )
    n.add_argument("--out", type=Path, required=True, help=OUT_HELP)
    n.add_argument(
        "--jrdb-calib",
        type=Path,
        default=None,
        help="JRDB calibration dir: enables the panorama 2D update",
    )
    n.add_argument("--formats", default="jrdb,kitti")
    n.add_argument(
        "--appearance",
        choices=("fused", "reid", "f3d"),
        default="fused",
        help="feature of 3D rows: 'features' (fused), 'f2d' or 'f3d' (raw mode's --appearance)",
    )
    n.add_argument(
        "--bundle",
        type=Path,
        default=None,
        help="the bundle that made the detections: its appearance fit, for a preset with "
        "association.appearance_calibration=bundle",
    )
    n.add_argument(
        "--fit-scores", metavar="DETECTOR", default=None,
        help="fit a score calibration (quantiles of the 3D rows' scores, no labels) on these "
        "files, write OUT/scores.yaml naming DETECTOR, and exit",
    )  # fmt: skip
    _scores_arg(n)
    _tracker_args(n, "jrdb")

    j = sub.add_parser(
        "jrdb", help="3D detections as JRDB label JSON (one <seq>.json per sequence)"
    )
    j.add_argument("--detections", type=Path, required=True)
    j.add_argument("--out", type=Path, required=True, help=OUT_HELP)
    j.add_argument("--jrdb-calib", type=Path, default=None)
    j.add_argument("--formats", default="jrdb,kitti")
    _scores_arg(j)
    _tracker_args(j, "jrdb")
    return ap


def _scores_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--scores", type=Path, default=None,
        help="score calibration YAML of your detector (npz --fit-scores): replaces the preset's "
        "scores section, so its score rules (calibrated ranks) mean the same on your detector",
    )  # fmt: skip


def fit_scores_cmd(args) -> int:
    """``--fit-scores``: quantiles of each class's 3D detection scores over the split."""
    from tracking.io.kitti.detections import read_pointrcnn_detections
    from tracking.io.kitti.layout import KittiTrackingLayout
    from tracking.scores import fit_calibrations

    layout = KittiTrackingLayout(args.root)
    names = [e.name for e in layout.sequences(args.split)]
    names = [n for n in names if args.sequences is None or n in args.sequences]
    scores = {
        c: [read_pointrcnn_detections(layout.detections_3d(c, n)).score for n in names]
        for c in args.classes
    }
    cals = fit_calibrations(scores, args.fit_scores)
    counts = {c: f"{sum(map(len, scores[c]))} detections in {len(names)} sequences" for c in cals}
    return _write_score_fit(args, cals, counts, "kitti")


def _write_score_fit(args, cals: dict, counts: dict[str, str], modes: str) -> int:
    """``OUT/scores.yaml`` of the fitted ``cals``; prints each class's count (``counts``) and
    fitted range, then the file's final path and the ``jrmot-track`` modes that take it."""
    from tracking.scores import calibrations_to_yaml

    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "scores.yaml"
    path.write_text(calibrations_to_yaml(cals))
    for c, cal in cals.items():
        lo, hi = cal.raw_range
        print(f"{c}: {counts[c]}, scores [{lo:.6g}, {hi:.6g}]")
    final = args.final_out / path.name  # args.out is run_into_out's staging folder
    print(f"wrote {final} (use: jrmot-track {modes} ... --scores {final})")
    return 0


def run_kitti_cmd(args) -> int:
    from tracking.config import load_preset
    from tracking.runners.kitti import KittiRunnerConfig, run_kitti_report
    from tracking.scores import read_calibrations

    if args.fit_scores:
        return fit_scores_cmd(args)
    overrides = parse_overrides(args.set)
    suffix = "_3d" if args.protocol == "3d" else ""

    def preset(c: str) -> str:
        if args.preset:
            return args.preset
        return "kitti_2d" if args.mode == "2d" else f"kitti_{c.lower()}{suffix}"

    configs = {c: load_preset(preset(c)).override(overrides) for c in args.classes}
    if args.scores is not None:
        for c, sc in read_calibrations(args.scores, args.classes).items():
            configs[c].scores = sc
    rc = KittiRunnerConfig(
        use_rrc=not args.no_rrc, mode=args.mode, on_bad_line="raise" if args.strict else "skip"
    )
    extra = {"command": "kitti", "strict": bool(args.strict)}
    report = run_kitti_report(
        args.root, args.out, args.classes, configs, rc, args.split, args.sequences, extra
    )
    log.info("wrote %d sequence files to %s", len(report.paths), args.out)
    print(report.tracks.table())
    skipped = f", skipped {len(report.skipped)} bad detection lines" if report.skipped else ""
    print(f"wrote {len(report.paths)} files and summary.json to {args.out}{skipped}")
    if report.tracks.empty_classes():
        print(f"warning: no track written for {report.tracks.empty_classes()} (see log)")
    if report.tracks.rejected_classes():
        print(
            f"error: no detection of {report.tracks.rejected_classes()} passes the birth score "
            "rules (score scale of another detector? see the log)"
        )
        return 3
    return 0


def write_summary(out: Path, summary: dict) -> Path:
    """``OUT/summary.json``: what the run wrote and what it skipped (counts and names)."""
    path = Path(out) / "summary.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")
    return path


def _run_base_frame(args, sequences) -> int:
    """Track (name, frames) sequences in a base/ground frame and write npz + result files."""
    from models.fusion.calibration import calibrated_preset
    from tracking.empty_output import no_track_reason
    from tracking.pipeline.results import write_sequence_outputs
    from tracking.pipeline.run import SequenceTracks
    from tracking.pipeline.tracker_setup import jrdb_tracker
    from tracking.scores import calibration_overrides

    overrides = parse_overrides(args.set)
    if args.strict:
        overrides["on_bad_detection"] = "raise"
    if args.scores is not None:
        overrides.update(calibration_overrides(args.scores))
    # only `npz` has a bundle and features; the others' presets must not ask for the fit
    bundle, appearance = getattr(args, "bundle", None), getattr(args, "appearance", "fused")
    cfg, _ = calibrated_preset(args.preset, overrides, bundle, appearance)
    camera = None
    if args.jrdb_calib is not None:
        from tracking.io.jrdb.calibration import read_jrdb_calibration

        camera = read_jrdb_calibration(args.jrdb_calib).stitched_camera()
    formats = [f for f in args.formats.split(",") if f]
    count = 0
    skipped: dict[str, dict[str, int]] = {}
    silent: dict[str, str] = {}
    off_scale: list[str] = []  # sequences whose raw 3D scores the preset's table does not fit
    for name, frames in sequences:
        tracker = jrdb_tracker(cfg, camera)
        sets = [tracker.step(fr) for fr in frames]
        tracks = SequenceTracks.from_tracksets(name, sets, [fr.frame for fr in frames])
        write_sequence_outputs(args.out, tracks, camera, formats)
        if tracker.stats.scores_off_scale:
            off_scale.append(name)
        reason = no_track_reason(name, tracker.stats, cfg, len(tracks.ids))
        if reason is not None:
            silent[name] = reason
            log.warning("%s", reason)
        if tracker.stats.skipped_rows_3d or tracker.stats.skipped_rows_2d:
            skipped[name] = {
                "rows_3d": int(tracker.stats.skipped_rows_3d),
                "rows_2d": int(tracker.stats.skipped_rows_2d),
            }
            log.warning(
                "%s: skipped %d 3D and %d 2D detection rows",
                name,
                tracker.stats.skipped_rows_3d,
                tracker.stats.skipped_rows_2d,
            )
        count += 1
    write_summary(
        args.out,
        {"command": args.command, "strict": bool(args.strict), "sequences": count,
         "skipped_detection_rows": skipped, "sequences_without_tracks": silent,
         "sequences_off_score_scale": off_scale},
    )  # fmt: skip
    print(f"tracked {count} sequences into {args.out}")
    if off_scale:
        print(
            f"warning: the 3D scores of {len(off_scale)} of {count} sequences "
            f"({', '.join(off_scale)}) do not look like those of detector "
            f"{cfg.scores.detector!r}, whose score table the preset's rules read; fit yours "
            "(jrmot-track npz --fit-scores) and pass it with --scores"
        )
    if silent:
        print(
            f"warning: no track written for {len(silent)} of {count} sequences with 3D "
            f"detections ({', '.join(silent)}; the log and summary.json say why)"
        )
    return 0


def _npz_files(paths: list[Path]) -> list[Path]:
    out = []
    for p in paths:
        out.extend(sorted(p.glob("*.npz")) if p.is_dir() else [p])
    if not out:
        raise SystemExit(f"no .npz detection files in {[str(p) for p in paths]}")
    return out


def fit_npz_scores_cmd(args, files: list[Path]) -> int:
    """``npz --fit-scores``: quantiles of the 3D rows' scores over the files (no labels)."""
    from tracking.runners.npz import read_detections_npz
    from tracking.scores import JRDB_CLASS, fit_calibrations

    parts: list[np.ndarray] = []
    for p in files:
        _, frames = read_detections_npz(p)
        parts.extend(fr.dets3d.scores for fr in frames)
    try:
        cals = fit_calibrations({JRDB_CLASS: parts}, args.fit_scores)
    except ValueError as e:
        raise SystemExit(f"{len(files)} files under {args.detections}: {e}") from e
    counts = {JRDB_CLASS: f"{sum(map(len, parts))} 3D detections in {len(files)} files"}
    return _write_score_fit(args, cals, counts, "npz|jrdb|raw")


def run_npz_cmd(args) -> int:
    from tracking.runners.npz import read_detections_npz

    files = _npz_files(args.detections)
    if args.fit_scores:
        return fit_npz_scores_cmd(args, files)
    return _run_base_frame(
        args, (read_detections_npz(p, appearance=args.appearance) for p in files)
    )


def run_jrdb_cmd(args) -> int:
    from tracking.io.jrdb.labels import read_labels_3d
    from tracking.types import Detections3D, FrameInput

    files = sorted(Path(args.detections).glob("*.json"))
    if not files:
        raise SystemExit(f"no <sequence>.json detection files in {args.detections}")

    def sequences():
        for path in files:
            labels = read_labels_3d(path)
            n = max(labels) + 1 if labels else 0
            empty = np.zeros((0, 7))
            # JRDB label JSON has no score field: every detection scores 1.0
            frames = [
                FrameInput(
                    f,
                    Detections3D(labels[f].boxes, np.ones(len(labels[f])))
                    if f in labels
                    else Detections3D(empty, np.zeros(0)),
                )
                for f in range(n)
            ]
            yield path.stem, frames

    return _run_base_frame(args, sequences())


def main(argv: list[str] | None = None) -> int:
    from tracking.pipeline.output_dir import run_into_out

    argv = list(sys.argv[1:] if argv is None else argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    command: Callable[[Any], int]
    if argv and argv[0] == "raw":
        from jrmot_train.track_raw import main as raw_main

        def command(_args) -> int:
            return raw_main(argv[1:])

        args = None
    else:
        args = build_parser().parse_args(argv)
        run = {"kitti": run_kitti_cmd, "npz": run_npz_cmd, "jrdb": run_jrdb_cmd}[args.command]

        def command(a) -> int:
            # staged beside --out, swapped in whole on success, with run_manifest.json
            return run_into_out(a, argv[1:], a.command, run)

    try:
        return command(args)
    except _input_errors() as err:  # bad input: one line, as jrmot-eval; bugs keep a traceback
        print(f"jrmot-track: error: {err}", file=sys.stderr)
        return 2


def _input_errors() -> tuple[type[BaseException], ...]:
    """The project's own error types for bad input (files, configs, frames)."""
    from tracking.evaluation.kitti import ResultFileError
    from tracking.io.errors import DataFormatError
    from tracking.pipeline.detection_block import PipelineError
    from tracking.sources.frame import SourceError
    from tracking.types import TrackerInputError

    errors: tuple[type[BaseException], ...] = (
        DataFormatError, TrackerInputError, SourceError, ConfigError, ResultFileError,
        PipelineError, FileNotFoundError, IsADirectoryError,
    )  # fmt: skip
    bundle = sys.modules.get("models.bundle")  # only where the run loaded it (it imports torch)
    if bundle is not None:
        errors += (bundle.BundleError,)
    return errors


if __name__ == "__main__":
    sys.exit(main())
