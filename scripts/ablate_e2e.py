"""The full pipeline against its ablations on held-out JRDB-format sequences, as JSON (+ a table).

    python scripts/ablate_e2e.py --root data/sample_jrdb --split test --bundle BUNDLE --out outputs/ablate
    python scripts/ablate_e2e.py --root data/sample_jrdb --split test --model-free --out outputs/ablate_mf

Variants come from conf/demo/default.yaml (``track.variants`` and ``track.ablations``):
tracker config overrides and pipeline switches of ``jrmot-track raw``. ``--model-free`` runs every
variant with the model-free stages (labels as 2D detections, colour histograms, frustum-centroid
boxes, concatenated features): the tracker's ablations without any trained model.
Each variant is scored in JRDB 3D mode (3D IoU, base frame): HOTA, DetA, AssA, MOTA, IDF1, IDSW.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

COLUMNS = ("HOTA", "DetA", "AssA", "MOTA", "IDF1", "IDSW")
MODEL_FREE = [
    "--detector",
    "labels",
    "--reid",
    "histogram",
    "--box3d",
    "centroid",
    "--fusion",
    "concat",
]


def main(argv: list[str] | None = None) -> int:
    from jrmot_train import track_raw
    from jrmot_train.demo import DEFAULT_CONFIG, variant_argv
    from tracking.pipeline.evaluate import evaluate_run

    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--root", type=Path, required=True)
    p.add_argument("--split", default="test")
    p.add_argument("--bundle", type=Path, default=None)
    p.add_argument("--model-free", action="store_true")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--config", type=Path, default=DEFAULT_CONFIG)
    p.add_argument("--variants", default=None, help="comma list (default: all in the config)")
    p.add_argument("--preset", default="jrdb")
    p.add_argument("--device", default="cpu")
    args = p.parse_args(argv)
    if not args.model_free and args.bundle is None:
        raise SystemExit("give --bundle, or --model-free")
    track_cfg = yaml.safe_load(args.config.read_text())["track"]
    variants = {**track_cfg["variants"], **(track_cfg.get("ablations") or {})}
    if args.variants:
        variants = {k: variants[k] for k in args.variants.split(",")}
    results = {}
    for name, spec in variants.items():
        pipe = (spec or {}).get("pipeline") or {}
        if args.model_free and set(pipe) & {"detector", "reid", "box3d", "fusion"}:
            continue  # a switch between learned and model-free stages means nothing here
        base = [
            "--root",
            str(args.root),
            "--split",
            args.split,
            "--out",
            str(args.out / name),
            "--preset",
            args.preset,
            "--device",
            args.device,
            "--formats",
            "jrdb",
        ]
        base += MODEL_FREE if args.model_free else ["--bundle", str(args.bundle)]
        track_raw.main(base + variant_argv(spec))
        results[name] = evaluate_run(args.root, args.out / name, split=args.split)
    table = {n: {c: m.get(c) for c in COLUMNS} for n, m in results.items()}
    print(
        json.dumps(
            {
                "root": str(args.root),
                "split": args.split,
                "model_free": args.model_free,
                "metrics": table,
            },
            indent=2,
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
