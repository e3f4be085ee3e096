"""``jrmot-eval``: score tracker outputs on a KITTI or JRDB layout; print a table, write JSON.

    jrmot-eval --mode kitti2d --gt-dir data/kitti_tracking --results my_tracker/ \\
        --seqmap data/kitti_tracking/seqmaps/train.seqmap --classes car pedestrian --out m.json

See docs/evaluation.md for the flags and the protocols.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

MODES = ("kitti2d", "kitti3d", "jrdb3d")
SIZE_ORDERS = ("true", "converter")  # tracking.evaluation.jrdb.SIZE_ORDERS (kept import-free)
TABLE_FIELDS = ("HOTA", "DetA", "AssA", "LocA", "MOTA", "MOTP", "IDSW", "Frag", "MT", "ML", "IDF1")
# kitti3d prints what AB3DMOT's evaluator prints (all of it goes to --out)
KITTI3D_FIELDS = (
    "sAMOTA", "AMOTA", "AMOTP", "MOTA", "MOTP", "IDS", "FRAG", "FP", "FN", "MT", "ML", "Recall",
    "Precision", "F1",
)  # fmt: skip
# Where a KITTI seqmap usually sits under --gt-dir when --seqmap is not given.
_SEQMAP_GUESSES = ("seqmaps/train.seqmap", "evaluate_tracking.seqmap.train", "seqmap")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="jrmot-eval", description=__doc__.split("\n")[0])
    p.add_argument("--mode", choices=MODES, default="kitti2d", help="benchmark protocol")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--gt-dir", type=Path, help="folder with label_02/ (or the labels)")
    src.add_argument(
        "--root",
        type=Path,
        help="jrdb3d: a JRDB-layout root; ground truth from its labels/labels_3d/ (needs --split)",
    )
    p.add_argument("--split", help="jrdb3d with --root: the split's sequences (splits.json)")
    p.add_argument("--results", required=True, type=Path, help="folder of SSSS.txt result files")
    p.add_argument(
        "--strict",
        action="store_true",
        help="jrdb3d: a missing result file is an error (default: scored as an empty output)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.add_argument("--seqmap", type=Path, help="sequence list 'SSSS empty 000000 END'")
    p.add_argument("--classes", nargs="+", default=["car", "pedestrian"], help="KITTI classes")
    p.add_argument(
        "--threshold",
        type=float,
        help="match threshold (default: kitti2d 0.5; kitti3d 0.25 with 3D IoU, 0.5 with 2D; jrdb3d 0.3)",
    )
    p.add_argument(
        "--iou",
        choices=("3d", "2d"),
        default="3d",
        help="kitti3d: 3D box IoU or 2D image-box IoU (AB3DMOT's evaluate.py 3D / 2D)",
    )
    p.add_argument(
        "--recall-curve",
        action="store_true",
        help="kitti3d: add the per-recall-point rows to --out",
    )
    p.add_argument("--out", type=Path, help="write {class: {metric: value}} JSON here")
    p.add_argument(
        "--by-distance", action="store_true", help="add MOTA/MOTP/IDSW per 5 m range to the JSON"
    )
    p.add_argument("--distance-plot", type=Path, help="PNG of the per-distance breakdown")
    p.add_argument(
        "--jrdb-vertical-union",
        action="store_true",
        help="reproduce the JRDB toolkit's vertical-union IoU bug (leaderboard comparability)",
    )
    p.add_argument(
        "--jrdb-toolkit",
        action="store_true",
        help="jrdb3d: every convention of the JRDB toolkit's own evaluation (= --jrdb-vertical-union "
        "--jrdb-size-order converter --max-distance inf); its numbers, MOTP as mean IoU",
    )
    p.add_argument(
        "--jrdb-size-order",
        choices=SIZE_ORDERS,
        default="true",
        help="jrdb3d: 'converter' scores boxes as the toolkit's IoU reads its converter's rows "
        "(footprint h x w, vertical extent l); see docs/evaluation.md",
    )
    p.add_argument(
        "--max-distance",
        type=float,
        default=25.0,
        help="JRDB range limit (m; 'inf' for none, as the toolkit's main branch)",
    )
    return p


def _find_seqmap(gt_dir: Path) -> Path | None:
    for guess in _SEQMAP_GUESSES:
        if (gt_dir / guess).is_file():
            return gt_dir / guess
    return None


def run(args: argparse.Namespace):
    """(metrics per class, distance rows per class or None)."""
    if args.mode == "jrdb3d":
        return _run_jrdb(args)
    return _run_kitti(args)


def _run_jrdb(args: argparse.Namespace):
    from tracking.evaluation.distance import distance_breakdown
    from tracking.evaluation.jrdb import (
        JRDB_CLASS,
        JrdbRules,
        evaluate_jrdb_per_sequence,
        jrdb_sequences,
        read_jrdb_run,
    )

    rules = JrdbRules(
        max_distance=args.max_distance,
        vertical_union=args.jrdb_vertical_union,
        size_order=args.jrdb_size_order,
        **({"clear_threshold": args.threshold} if args.threshold is not None else {}),
    )
    gt_dir, sequences = args.gt_dir, None
    if args.root is not None:
        from tracking.io.jrdb.splits import read_split

        if args.split is None:
            raise ValueError("--root needs --split (a split of the root's splits.json)")
        gt_dir, sequences = args.root, read_split(args.root, args.split)
    gt, res, n_frames, missing = read_jrdb_run(
        gt_dir, args.results, args.seqmap, sequences, strict=args.strict
    )
    if missing:
        _warn_missing(missing, len(gt), args.results)
    with _progress(len(gt), "jrmot-eval", not args.no_progress) as advance:
        per_seq = evaluate_jrdb_per_sequence(gt, res, n_frames, rules, on_sequence=advance)
    metrics = {JRDB_CLASS: dict(per_seq["COMBINED"])}
    metrics["per_sequence"] = per_seq  # type: ignore[assignment]
    metrics["missing_sequences"] = missing  # type: ignore[assignment]
    distance = None
    if args.by_distance or args.distance_plot is not None:
        seqs = jrdb_sequences(gt, res, n_frames, rules)
        distance = {JRDB_CLASS: distance_breakdown(seqs, rules.clear_threshold)}
    return metrics, distance


def _warn_missing(missing: list[str], n: int, results: Path) -> None:
    """Loud, on stderr: a partial run is scored as if the tracker output nothing there."""
    bar = "!" * 72
    print(
        f"{bar}\njrmot-eval: WARNING: {len(missing)} of {n} sequences have no result file in "
        f"{results}; they are scored as empty output (every ground-truth box missed), as the "
        f"JRDB leaderboard scores a missing file (--strict makes this an error):\n  "
        + "\n  ".join(missing)
        + f"\n{bar}",
        file=sys.stderr,
    )


def _progress(total: int, what: str, enabled: bool):
    from tracking.progress import progress_bar

    return progress_bar(total, what, "sequences", enabled=enabled)


def _run_kitti(args: argparse.Namespace):
    from tracking.evaluation.benchmark import (
        kitti_rules,
        kitti_scored_sequences,
        load_kitti_classes,
    )
    from tracking.evaluation.distance import distance_breakdown
    from tracking.evaluation.summary import evaluate_sequences

    seqmap = args.seqmap or _find_seqmap(args.gt_dir)
    if seqmap is None:
        raise FileNotFoundError(f"no seqmap given and none found under {args.gt_dir}")
    classes = [c.lower() for c in args.classes]
    if args.mode == "kitti3d":
        from tracking.evaluation.ab3dmot import evaluate_ab3dmot, kitti3d_metrics

        ab3d = evaluate_ab3dmot(
            args.gt_dir, args.results, seqmap, classes, args.threshold, args.iou
        )
        ab3d_metrics = {c: kitti3d_metrics(r, curve=args.recall_curve) for c, r in ab3d.items()}
        if not (args.by_distance or args.distance_plot is not None):
            return ab3d_metrics, None
    rules = kitti_rules(args.mode, args.threshold)
    per_class = load_kitti_classes(args.gt_dir, args.results, seqmap, classes, args.mode, rules)
    scored = kitti_scored_sequences(per_class, rules)
    thr = rules.match_threshold
    metrics = {c: evaluate_sequences(scored[c], thr, thr) for c in classes}
    if args.mode == "kitti3d":  # the breakdown keeps its own matching (3D IoU at the threshold)
        metrics = ab3d_metrics
    distance = None
    if args.by_distance or args.distance_plot is not None:
        distance = {c: distance_breakdown(scored[c], thr) for c in classes}
    return metrics, distance


def print_table(metrics: dict, mode: str) -> None:
    """One row per class; in jrdb3d one row per sequence and the COMBINED row (TrackEval's)."""
    from rich.console import Console
    from rich.table import Table

    fields = KITTI3D_FIELDS if mode == "kitti3d" else TABLE_FIELDS
    rows = metrics.get("per_sequence") or {c: m for c, m in metrics.items() if isinstance(m, dict)}
    table = Table(title=f"jrmot-eval ({mode})")
    table.add_column("sequence" if "per_sequence" in metrics else "class")
    for f in fields:
        table.add_column(f, justify="right")
    for i, (name, m) in enumerate(rows.items()):
        cells = [f"{m[f]:.2f}" if isinstance(m[f], float) else str(m[f]) for f in fields if f in m]
        table.add_row(name, *cells, end_section="per_sequence" in metrics and i == len(rows) - 2)
    console = Console()
    if console.width < 150:  # keep every column readable when piped or in a narrow terminal
        console = Console(width=150)
    console.print(table)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.root is not None and args.mode != "jrdb3d":
        parser.error("--root is for --mode jrdb3d (KITTI modes take --gt-dir)")
    if args.jrdb_toolkit:
        args.jrdb_vertical_union, args.jrdb_size_order = True, "converter"
        args.max_distance = float("inf")
    try:
        metrics, distance = run(args)
    except (ValueError, FileNotFoundError) as err:
        print(f"jrmot-eval: error: {err}", file=sys.stderr)
        return 2
    print_table(metrics, args.mode)
    if distance is not None and args.by_distance:
        for cls, rows in distance.items():
            metrics[cls]["by_distance"] = rows  # type: ignore[assignment]
    if args.distance_plot is not None and distance is not None:
        from tracking.evaluation.distance import plot_distance_breakdown

        for cls, rows in distance.items():
            path = args.distance_plot
            if len(distance) > 1:
                path = path.with_name(f"{path.stem}_{cls}{path.suffix}")
            plot_distance_breakdown(rows, path, title=f"{cls} ({args.mode})")
            print(f"wrote {path}")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(metrics, indent=2) + "\n")
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
