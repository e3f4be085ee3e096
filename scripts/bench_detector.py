"""Does the default detector recipe learn? Train it briefly on CPU and print JSON.

Composes ``experiment=sample_detector`` (YOLOv3-tiny, a new 1-class head on the COCO backbone),
measures COCO AP / AP50 on validation panoramas of the generated sample set before training (the
untrained head) and after ``--steps`` optimiser steps, and the training throughput in tiles/s.
For reference it also scores the COCO model's own ``person`` class, untouched (zero-shot).

    python -m datamodules.sample.cli --out data/sample_jrdb   # once
    python scripts/fetch_weights.py                            # once: COCO yolov3-tiny
    python scripts/bench_detector.py --steps 60

Extra Hydra overrides go after ``--``: ``python scripts/bench_detector.py -- model.freeze_layers=13``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def set_score_floor(net: torch.nn.Module, floor: float) -> None:
    """Inference keeps candidates down to ``floor`` (training is unaffected)."""
    if hasattr(net, "score_thresh"):
        net.score_thresh = floor  # YOLO
    else:
        net.model.roi_heads.score_thresh = floor  # torchvision R-CNN


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data-dir", default=str(ROOT / "data"), help="holds sample_jrdb/")
    parser.add_argument("--experiment", default="sample_detector")
    parser.add_argument("--steps", type=int, default=60, help="optimiser steps to train")
    parser.add_argument("--val-frames", type=int, default=20)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--no-coco-reference", action="store_true")
    parser.add_argument(
        "--eval-score-thresh",
        type=float,
        default=0.001,
        help="inference score floor for the AP evaluations (the untrained head scores ~0.005)",
    )
    parser.add_argument("overrides", nargs="*", help="Hydra overrides")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    import lightning as L
    from hydra import compose, initialize_config_dir
    from hydra.core.hydra_config import HydraConfig

    from jrmot_train.modules.detection import evaluate_panoramas
    from jrmot_train.utils import build_data_and_model
    from models.detection import build_detector

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose(
            "train.yaml",
            overrides=[
                f"experiment={args.experiment}",
                f"paths.data_dir={args.data_dir}",
                "paths.output_dir=/tmp/jrmot_bench_detector",
                f"data.max_val_frames={args.val_frames}",
                *args.overrides,
            ],
            return_hydra_config=True,
        )
    HydraConfig.instance().set_config(cfg)
    L.seed_everything(cfg.seed, workers=True, verbose=False)
    datamodule, module = build_data_and_model(cfg)
    datamodule.setup("fit")
    set_score_floor(module.net, args.eval_score_thresh)
    frames = [datamodule.val_source.frame(i) for i in range(len(datamodule.val_source))]
    tiling = module.tiling
    result: dict = {
        "experiment": args.experiment,
        "net": {k: v for k, v in module.net_config.items() if k != "cfg_text"},
        "train_tiles_per_epoch": len(datamodule.train_set),
        "val_panoramas": len(frames),
        "val_people": int(sum(len(f.boxes) - int(f.ignore.sum()) for f in frames)),
        "threads": args.threads,
    }
    if not args.no_coco_reference and module.net_config.get("family") == "yolo":
        coco = build_detector(**{**module.net_config, "num_classes": 80, "keep_classes": [0]})
        t0 = time.perf_counter()
        result["coco_person_zero_shot"] = evaluate_panoramas(coco, frames, tiling)
        result["eval_seconds"] = time.perf_counter() - t0
        del coco
    result["before"] = evaluate_panoramas(module.net, frames, tiling)

    trainer = L.Trainer(
        accelerator="cpu",
        devices=1,
        max_steps=args.steps,
        max_epochs=-1,
        limit_val_batches=0,
        num_sanity_val_steps=0,
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
    )
    t0 = time.perf_counter()
    trainer.fit(module, datamodule=datamodule)
    seconds = time.perf_counter() - t0
    batch = int(cfg.data.batch_size)
    result["train"] = {
        "steps": trainer.global_step,
        "batch_size": batch,
        "seconds": round(seconds, 2),
        "images_per_s": round(trainer.global_step * batch / seconds, 3),
        "final_loss": float(trainer.callback_metrics.get("train/loss", float("nan"))),
    }
    result["after"] = evaluate_panoramas(module.net, frames, tiling)
    result["gain_AP50"] = result["after"]["AP50"] - result["before"]["AP50"]
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
