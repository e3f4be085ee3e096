"""Does the re-id recipe learn? Train it briefly on the CPU and print JSON: rank-1 / mAP on the
held-out identities before and after, and the training throughput (images/s).

    python scripts/bench_reid.py                                   # experiment=sample_reid (from scratch)
    python scripts/bench_reid.py --experiment sample_reid_finetune # from ImageNet (fetch_weights.py first)
    python scripts/bench_reid.py --experiment synthetic_reid       # no data files needed

Uses the real recipe config (``conf/experiment/<name>.yaml``) with the overrides given; no
checkpoints or logs are written. Validation is switched off during the fit so the throughput
counts training only.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(PROJECT_ROOT))


def compose_recipe(experiment: str, overrides: list[str], output_dir: str):
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(PROJECT_ROOT / "conf"), version_base="1.3"):
        return compose(
            "train.yaml",
            overrides=[
                f"experiment={experiment}",
                f"paths.output_dir={output_dir}",
                f"paths.root_dir={PROJECT_ROOT}",
                *overrides,
            ],
        )


def validate(model, datamodule) -> dict[str, float]:
    import lightning as L

    trainer = L.Trainer(
        accelerator="cpu",
        devices=1,
        logger=False,
        enable_progress_bar=False,
        enable_checkpointing=False,
        enable_model_summary=False,
    )
    result = trainer.validate(model, datamodule=datamodule, verbose=False)[0]
    return {
        "rank1": round(float(result["val/rank1"]), 4),
        "mAP": round(float(result["val/mAP"]), 4),
        "queries": int(result["val/num_queries"]),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--experiment", default="sample_reid")
    parser.add_argument("--epochs", type=int, default=4)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument(
        "--weights", default=None, help="override model.net.weights: none or a spec"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("overrides", nargs="*", help="extra Hydra overrides, e.g. data.p=4")
    args = parser.parse_args(argv)

    import lightning as L
    import torch
    from hydra.utils import instantiate

    from jrmot_train.utils import build_data_and_model

    torch.set_num_threads(args.threads)
    overrides = [
        f"seed={args.seed}",
        f"trainer.max_epochs={args.epochs}",
        "+trainer.limit_val_batches=0",
        "+trainer.num_sanity_val_steps=0",
        "callbacks=none",
        "~logger",
        *args.overrides,
    ]
    if args.weights is not None:
        overrides.append(
            "model.net.weights=" + ("null" if args.weights == "none" else args.weights)
        )
    with tempfile.TemporaryDirectory(prefix="bench_reid-") as tmp:
        cfg = compose_recipe(args.experiment, overrides, tmp)
        L.seed_everything(cfg.seed, workers=True, verbose=False)
        datamodule, model = build_data_and_model(cfg)
        datamodule.setup()
        before = validate(model, datamodule)
        trainer = instantiate(
            cfg.trainer,
            logger=False,
            enable_checkpointing=False,
            enable_progress_bar=False,
            enable_model_summary=False,
        )
        start = time.perf_counter()
        trainer.fit(model, datamodule=datamodule)
        fit_wall = time.perf_counter() - start
        after = validate(model, datamodule)
    images = trainer.global_step * datamodule.p * datamodule.k
    report = {
        "experiment": args.experiment,
        "source": type(datamodule.source).__name__,
        "data": str(getattr(datamodule.source, "root", "generated")),
        "train": {
            "crops": len(datamodule.train_set),
            "identities": len(datamodule.train_set.identity_names),
        },
        "val": {
            "crops": len(datamodule.val_set),
            "identities": len(datamodule.val_set.identity_names),
        },
        "backbone": cfg.model.net.backbone,
        "weights": cfg.model.net.weights,
        "trunk_lr_scale": cfg.model.trunk_lr_scale,
        "freeze_trunk_bn": cfg.model.freeze_trunk_bn,
        "input_hw": list(datamodule.input_hw),
        "batch": f"P{datamodule.p} x K{datamodule.k}",
        "epochs": args.epochs,
        "steps": trainer.global_step,
        "threads": args.threads,
        "before": before,
        "after": after,
        "fit_wall_s": round(fit_wall, 1),
        "train_images_per_s": round(images / fit_wall, 1),
    }
    print(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
