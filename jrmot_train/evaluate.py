"""Run the validation loop of a checkpoint: ``python -m jrmot_train.evaluate experiment=sample_reid
ckpt_path=PATH`` (console: jrmot-evaluate). Prints and returns the metrics."""

from __future__ import annotations

import json
import logging
from collections.abc import Mapping
from pathlib import Path

import hydra
import lightning as L
from hydra.utils import instantiate
from omegaconf import DictConfig

from conf import HYDRA_CONFIG_PATH
from jrmot_train.utils import build_data_and_model, instantiate_loggers

log = logging.getLogger(__name__)


def evaluate(cfg: DictConfig) -> dict[str, float]:
    ckpt = cfg.get("ckpt_path")
    if not ckpt or not Path(ckpt).is_file():
        raise FileNotFoundError(f"ckpt_path={ckpt!r}: give an existing checkpoint file")
    datamodule, model = build_data_and_model(cfg)
    trainer: L.Trainer = instantiate(
        cfg.trainer, logger=instantiate_loggers(cfg.get("logger")) or False
    )
    results: list[Mapping[str, float]] = trainer.validate(
        model=model, datamodule=datamodule, ckpt_path=ckpt, weights_only=False
    )
    metrics = {k: float(v) for k, v in results[0].items()} if results else {}
    out = Path(cfg.paths.output_dir) / "metrics.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(metrics, indent=2) + "\n")
    log.info("metrics of %s: %s (written to %s)", ckpt, metrics, out)
    return metrics


@hydra.main(version_base="1.3", config_path=HYDRA_CONFIG_PATH, config_name="eval.yaml")
def main(cfg: DictConfig) -> None:
    print(json.dumps(evaluate(cfg), indent=2))


if __name__ == "__main__":
    main()
