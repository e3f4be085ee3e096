"""Train a recipe: ``python -m jrmot_train.train experiment=sample_reid`` (console: jrmot-train).

Composes ``conf/train.yaml``; see docs/training.md for the config groups and how to add a recipe.
Returns the value of ``optimized_metric`` so Hydra sweepers can optimise it.
"""

from __future__ import annotations

import logging
from typing import Any, cast

import hydra
import lightning as L
from hydra.utils import instantiate
from lightning.pytorch.callbacks import ModelCheckpoint
from omegaconf import DictConfig, OmegaConf

from conf import HYDRA_CONFIG_PATH
from jrmot_train.utils import (
    build_data_and_model,
    instantiate_callbacks,
    instantiate_loggers,
    metric_value,
)

log = logging.getLogger(__name__)


def train(cfg: DictConfig) -> tuple[dict[str, Any], dict[str, Any]]:
    """Fit (and optionally re-validate the best checkpoint); returns (metrics, objects)."""
    if cfg.get("seed") is not None:
        L.seed_everything(cfg.seed, workers=True)
    datamodule, model = build_data_and_model(cfg)
    callbacks = instantiate_callbacks(cfg.get("callbacks"))
    loggers = instantiate_loggers(cfg.get("logger"))
    log.info("instantiating trainer <%s>", cfg.trainer._target_)
    trainer: L.Trainer = instantiate(cfg.trainer, callbacks=callbacks, logger=loggers or False)
    for logger in loggers:
        logger.log_hyperparams(cast(dict[str, Any], OmegaConf.to_container(cfg, resolve=True)))

    if cfg.get("train", True):
        # Our own checkpoints hold config objects (optimizer partials): a full unpickle is intended.
        trainer.fit(
            model=model, datamodule=datamodule, ckpt_path=cfg.get("ckpt_path"), weights_only=False
        )
    metrics = {k: v for k, v in trainer.callback_metrics.items()}
    if cfg.get("test", False):
        ckpt_cb = trainer.checkpoint_callback
        best = ckpt_cb.best_model_path if isinstance(ckpt_cb, ModelCheckpoint) else ""
        trainer.validate(
            model=model, datamodule=datamodule, ckpt_path=best or None, weights_only=False
        )
        metrics.update({f"best/{k}": v for k, v in trainer.callback_metrics.items()})
    objects = {"cfg": cfg, "datamodule": datamodule, "model": model, "trainer": trainer}
    return metrics, objects


@hydra.main(version_base="1.3", config_path=HYDRA_CONFIG_PATH, config_name="train.yaml")
def main(cfg: DictConfig) -> float | None:
    if cfg.get("print_config", True):
        log.info("config:\n%s", OmegaConf.to_yaml(cfg, resolve=False))
    metrics, _ = train(cfg)
    return metric_value(metrics, cfg.get("optimized_metric"))


if __name__ == "__main__":
    main()
