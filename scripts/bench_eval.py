"""Time jrmot's evaluator against trackeval (1.3.0) on the same KITTI files; print JSON.

    python scripts/bench_eval.py [--data ../shared/data/kitti_tracking] [--repeats 3]

Both run in this process on one core: ours is ``evaluate_kitti`` (kitti2d, Car + Pedestrian,
reading the files included); trackeval is ``Evaluator`` + ``Kitti2DBox`` with HOTA, CLEAR and
Identity, printing and file output off. Reports the median wall time of each and the HOTA /
MOTA / IDF1 both computed.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tracking.evaluation.benchmark import evaluate_kitti  # noqa: E402

CLASSES = ("car", "pedestrian")


def run_ours(root: Path, tracker: str) -> dict:
    return evaluate_kitti(root, root / tracker, root / "seqmaps" / "train.seqmap", CLASSES)


def trackeval_layout(root: Path, tracker: str, tmp: Path) -> tuple[Path, Path]:
    """trackeval wants GT_FOLDER/{label_02, evaluate_tracking.seqmap.train} and
    TRACKERS_FOLDER/<name>/data/SSSS.txt; build that from symlinks."""
    gt = tmp / "gt"
    gt.mkdir()
    (gt / "label_02").symlink_to(root / "label_02")
    (gt / "evaluate_tracking.seqmap.train").symlink_to(root / "seqmaps" / "train.seqmap")
    trk = tmp / "trackers" / "T"
    trk.mkdir(parents=True)
    (trk / "data").symlink_to(root / tracker)
    return gt, tmp / "trackers"


def run_trackeval(gt: Path, trackers: Path) -> dict:
    import trackeval

    eval_cfg = trackeval.Evaluator.get_default_eval_config()
    eval_cfg.update(
        USE_PARALLEL=False, PRINT_RESULTS=False, PRINT_CONFIG=False, TIME_PROGRESS=False,
        OUTPUT_SUMMARY=False, OUTPUT_DETAILED=False, PLOT_CURVES=False, DISPLAY_LESS_PROGRESS=True,
    )  # fmt: skip
    ds_cfg = trackeval.datasets.Kitti2DBox.get_default_dataset_config()
    ds_cfg.update(
        GT_FOLDER=str(gt), TRACKERS_FOLDER=str(trackers), SPLIT_TO_EVAL="train",
        CLASSES_TO_EVAL=list(CLASSES), PRINT_CONFIG=False,
    )  # fmt: skip
    metric_cfg = {"THRESHOLD": 0.5, "PRINT_CONFIG": False}
    with contextlib.redirect_stdout(io.StringIO()):
        evaluator = trackeval.Evaluator(eval_cfg)
        metrics = [
            trackeval.metrics.HOTA(metric_cfg),
            trackeval.metrics.CLEAR(metric_cfg),
            trackeval.metrics.Identity(metric_cfg),
        ]
        res, _ = evaluator.evaluate([trackeval.datasets.Kitti2DBox(ds_cfg)], metrics)
    out = {}
    combined = res["Kitti2DBox"]["T"]["COMBINED_SEQ"]
    for cls in CLASSES:
        r = combined[cls]
        out[cls] = {
            "HOTA": 100 * float(r["HOTA"]["HOTA"].mean()),
            "MOTA": 100 * float(r["CLEAR"]["MOTA"]),
            "IDF1": 100 * float(r["Identity"]["IDF1"]),
        }
    return out


def main() -> None:
    default = Path(__file__).resolve().parents[2] / "shared" / "data" / "kitti_tracking"
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--data", type=Path, default=Path(os.environ.get("JRMOT_KITTI", default)))
    p.add_argument("--tracker", default="trackers_CIWT_2d")
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args()
    ours_t, theirs_t = [], []
    ours = theirs = None
    with tempfile.TemporaryDirectory() as tmp:
        gt, trackers = trackeval_layout(args.data, args.tracker, Path(tmp))
        for _ in range(args.repeats):  # interleaved, so machine load hits both alike
            t0 = time.perf_counter()
            ours = run_ours(args.data, args.tracker)
            ours_t.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            theirs = run_trackeval(gt, trackers)
            theirs_t.append(time.perf_counter() - t0)
    assert ours is not None and theirs is not None
    report = {
        "benchmark": "KITTI tracking train split, kitti2d, Car + Pedestrian, HOTA+CLEAR+Identity",
        "tracker": args.tracker,
        "repeats": args.repeats,
        "jrmot_eval_s": round(statistics.median(ours_t), 3),
        "trackeval_s": round(statistics.median(theirs_t), 3),
        "speedup": round(statistics.median(theirs_t) / statistics.median(ours_t), 2),
        "jrmot_eval_all_s": [round(t, 3) for t in ours_t],
        "trackeval_all_s": [round(t, 3) for t in theirs_t],
        "metrics": {
            cls: {
                k: {"jrmot": round(ours[cls][k], 4), "trackeval": round(theirs[cls][k], 4)}
                for k in ("HOTA", "MOTA", "IDF1")
            }
            for cls in CLASSES
        },
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
