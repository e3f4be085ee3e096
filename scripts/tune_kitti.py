"""Run the tracker on the KITTI train split and score it: trackeval 1.3.0 (KITTI 2D rules, HOTA)
and/or AB3DMOT's 3D protocol (``tracking.evaluation`` kitti3d = AB3DMOT's evaluate.py, 3D IoU 0.25).

    python scripts/tune_kitti.py --cls Car --preset kitti_car [--set association.p_assn=0.6 ...]
    python scripts/tune_kitti.py --cls Car --preset kitti_car --ablation
    python scripts/tune_kitti.py --cls Pedestrian --preset kitti_pedestrian_3d --protocol 3d \
        --grid lifecycle.n_term=4,8,12
    python scripts/tune_kitti.py --cls Car --preset kitti_car --protocol both --per-sequence

Prints one JSON line per run: the overrides and HOTA / DetA / AssA / MOTA / IDSW / IDF1 (2d),
sAMOTA / AMOTA / MOTA@best / IDSW / FRAG / FP / FN (3d), with ``--per-sequence`` also the 3D
protocol's per-sequence sAMOTA / MOTA. Score rules in the presets are calibrated ranks
(``tracking/scores.py``), so grid values such as ``lifecycle.birth_min_score=0.3,0.5`` are
quantiles of the detector's own scores.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tracking.config import load_preset, parse_overrides  # noqa: E402
from tracking.runners.kitti import KittiRunnerConfig, run_kitti  # noqa: E402

DEFAULT_DATA = Path(
    os.environ.get("JRMOT_SHARED_DATA", Path(__file__).resolve().parents[2] / "shared" / "data")
)

ABLATIONS = {
    "full": {},
    "no_2d_update": {"association.update_2d": False},
    "no_2d_only_round": {"association.second_round_2d": False},
    "no_rrc": "no_rrc",  # PointRCNN only: no dual update and no 2D-only detections
    "mbest_everywhere": {"association.method": "mbest", "association.m_best": 10},
    "no_heading_flip": {"kalman.heading_flip": False},
    "2d_update_when_truncated": {"association.skip_2d_update_if_truncated": False},
    "paper_n_term_2": {"lifecycle.n_term": 2},
    "no_birth_score_rule": {"lifecycle.birth_min_score": "-inf"},
    "no_output_score_rule": {"output.min_mean_score": "-inf"},
    "no_track_score_filter": {"output.min_track_score": "-inf"},  # the offline whole-track rule
    "paper_gate_0.95": {"association.gate_probability": 0.95},
    "projected_2d_boxes": {"output.box2d": "projected"},
}


def trackeval_kitti_2d(data_root: Path, tracker_data: Path, cls: str, split: str = "train") -> dict:
    """HOTA/CLEAR/Identity of the result files in ``tracker_data`` (trackeval's Kitti2DBox)."""
    import trackeval

    with tempfile.TemporaryDirectory() as tmp:
        gt = Path(tmp) / "gt"
        gt.mkdir()
        (gt / "label_02").symlink_to(data_root / "kitti_tracking" / "label_02")
        shutil.copy(
            data_root / "kitti_tracking" / "seqmaps" / f"{split}.seqmap",
            gt / f"evaluate_tracking.seqmap.{split}",
        )
        trk = Path(tmp) / "trackers" / "jrmot" / "data"
        trk.parent.mkdir(parents=True)
        trk.symlink_to(tracker_data.resolve())
        ev_cfg = trackeval.Evaluator.get_default_eval_config()
        ev_cfg.update(
            PRINT_RESULTS=False, PRINT_CONFIG=False, TIME_PROGRESS=False, OUTPUT_SUMMARY=False,
            OUTPUT_DETAILED=False, PLOT_CURVES=False, DISPLAY_LESS_PROGRESS=True,
        )  # fmt: skip
        ds_cfg = trackeval.datasets.Kitti2DBox.get_default_dataset_config()
        ds_cfg.update(
            GT_FOLDER=str(gt), TRACKERS_FOLDER=str(Path(tmp) / "trackers"), SPLIT_TO_EVAL=split,
            CLASSES_TO_EVAL=[cls.lower()], PRINT_CONFIG=False, OUTPUT_FOLDER=str(Path(tmp) / "out"),
        )  # fmt: skip
        with contextlib.redirect_stdout(io.StringIO()):
            metrics = [
                trackeval.metrics.HOTA(),
                trackeval.metrics.CLEAR(),
                trackeval.metrics.Identity(),
            ]
            res, _ = trackeval.Evaluator(ev_cfg).evaluate(
                [trackeval.datasets.Kitti2DBox(ds_cfg)], metrics
            )
    r = res["Kitti2DBox"]["jrmot"]["COMBINED_SEQ"][cls.lower()]
    return {
        "HOTA": round(100 * float(r["HOTA"]["HOTA"].mean()), 2),
        "DetA": round(100 * float(r["HOTA"]["DetA"].mean()), 2),
        "AssA": round(100 * float(r["HOTA"]["AssA"].mean()), 2),
        "LocA": round(100 * float(r["HOTA"]["LocA"].mean()), 2),
        "MOTA": round(100 * float(r["CLEAR"]["MOTA"]), 2),
        "IDSW": int(r["CLEAR"]["IDSW"]),
        "Frag": int(r["CLEAR"]["Frag"]),
        "IDF1": round(100 * float(r["Identity"]["IDF1"]), 2),
    }


KEYS_3D = ("sAMOTA", "AMOTA", "AMOTP", "MOTA@best", "MOTP@best", "IDSW@best", "Frag@best")
KEYS_3D += ("CLR_FP@best", "CLR_FN@best")


def ab3dmot_3d(data_root: Path, tracker_data: Path, cls: str, per_sequence: bool = False) -> dict:
    """AB3DMOT's 3D protocol (3D IoU 0.25, sAMOTA over 40 recall points) by tracking.evaluation;
    ``per_sequence``: also each sequence scored alone (its own threshold sweep)."""
    from tracking.evaluation.benchmark import evaluate_kitti

    kt = data_root / "kitti_tracking"
    seqmap = kt / "seqmaps" / "train.seqmap"
    m = evaluate_kitti(kt, tracker_data, seqmap, [cls], mode="kitti3d")[cls.lower()]
    out = {k: _r(m[k]) for k in KEYS_3D}
    if per_sequence:
        with tempfile.TemporaryDirectory() as tmp:
            seqs = {}
            for line in seqmap.read_text().splitlines():
                if not line.strip():
                    continue
                one = Path(tmp) / f"{line.split()[0]}.seqmap"
                one.write_text(line + "\n")
                s = evaluate_kitti(kt, tracker_data, one, [cls], mode="kitti3d")[cls.lower()]
                seqs[line.split()[0]] = {
                    k: _r(s[k]) for k in ("sAMOTA", "MOTA@best", "CLR_FP@best", "CLR_FN@best")
                }
        out["per_sequence"] = seqs
    return out


def _r(v):
    return round(float(v), 2) if isinstance(v, float) else v


def run_and_score(
    data_root: Path,
    cls: str,
    preset: str,
    overrides: dict,
    no_rrc: bool = False,
    protocol: str = "2d",
    per_sequence: bool = False,
) -> dict:
    cfg = load_preset(preset).override(overrides)
    rc = KittiRunnerConfig(use_rrc=not no_rrc)
    with tempfile.TemporaryDirectory() as tmp:
        run_kitti(data_root / "kitti_tracking", tmp, cls, cfg, rc)
        out = {}
        if protocol in ("2d", "both"):
            out.update(trackeval_kitti_2d(data_root, Path(tmp), cls))
        if protocol in ("3d", "both"):
            out.update(ab3dmot_3d(data_root, Path(tmp), cls, per_sequence))
        return out


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--cls", default="Car", choices=["Car", "Pedestrian"])
    ap.add_argument("--preset", default="kitti")
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--set", nargs="*", default=[], help="dotted overrides key=value")
    ap.add_argument("--grid", nargs="*", default=[], help="key=v1,v2,... one run per value")
    ap.add_argument("--ablation", action="store_true", help="each switch off in turn")
    ap.add_argument(
        "--protocol", default="2d", choices=["2d", "3d", "both"],
        help="2d: trackeval 1.3.0 KITTI 2D (HOTA/MOTA); 3d: AB3DMOT's 3D protocol (sAMOTA); both",
    )  # fmt: skip
    ap.add_argument(
        "--per-sequence", action="store_true", help="3d: also score each sequence alone"
    )
    ap.add_argument(
        "--results", type=Path, default=None,
        help="score this folder of result files (e.g. another tracker's) instead of running",
    )  # fmt: skip
    args = ap.parse_args()
    if args.results is not None:
        scores = {}
        if args.protocol in ("2d", "both"):
            scores.update(trackeval_kitti_2d(args.data, args.results, args.cls))
        if args.protocol in ("3d", "both"):
            scores.update(ab3dmot_3d(args.data, args.results, args.cls, args.per_sequence))
        print(json.dumps({"name": str(args.results), "cls": args.cls, **scores}))
        return
    base = parse_overrides(args.set)
    runs: list[tuple[str, dict, bool]] = []
    if args.ablation:
        for name, ov in ABLATIONS.items():
            if ov == "no_rrc":
                runs.append((name, base, True))
            else:
                runs.append((name, {**base, **ov}, False))
    elif args.grid:
        for g in args.grid:
            key, _, values = g.partition("=")
            # "k=1,2,3" or "k=[1,2],[3,4]": the values as one YAML flow sequence
            for v in yaml.safe_load(f"[{values}]"):
                runs.append((f"{key}={v}", {**base, key: v}, False))
    else:
        runs.append(("run", base, False))
    for name, ov, no_rrc in runs:
        scores = run_and_score(
            args.data, args.cls, args.preset, ov, no_rrc, args.protocol, args.per_sequence
        )
        print(
            json.dumps(
                {"name": name, "cls": args.cls, "preset": args.preset, "overrides": ov, **scores}
            ),
            flush=True,
        )


if __name__ == "__main__":
    main()
