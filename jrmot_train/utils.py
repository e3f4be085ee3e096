"""Helpers of the Hydra entry points: instantiating the config groups, the data -> model
handshake, metric lookup for sweeps."""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

import lightning as L
from hydra.utils import instantiate
from lightning.pytorch.callbacks import Callback
from lightning.pytorch.loggers import Logger
from omegaconf import DictConfig, OmegaConf, open_dict

log = logging.getLogger(__name__)


def instantiate_group(config: DictConfig | None, what: str) -> list[Any]:
    """Instantiate every ``_target_`` entry of a mapping group (callbacks, loggers); ``null``
    entries (switched off from the command line) are skipped."""
    if not config:
        return []
    if not isinstance(config, DictConfig):
        raise TypeError(f"{what} config must be a mapping of name -> {{_target_: ...}}")
    objects = []
    for name, entry in config.items():
        if entry is None:
            continue
        if not isinstance(entry, DictConfig) or "_target_" not in entry:
            raise ValueError(f"{what}.{name!s} has no _target_")
        log.info("instantiating %s.%s <%s>", what, name, entry._target_)
        objects.append(instantiate(entry))
    return objects


def instantiate_callbacks(config: DictConfig | None) -> list[Callback]:
    return instantiate_group(config, "callbacks")


def instantiate_loggers(config: DictConfig | None) -> list[Logger]:
    return instantiate_group(config, "logger")


def merge_data_into_model_config(
    model_cfg: DictConfig, datamodule: L.LightningDataModule
) -> DictConfig:
    """A datamodule may know values the model needs (number of identities, normalisation):
    ``datamodule.model_config_overrides() -> dict`` is merged into ``cfg.model``."""
    hook = getattr(datamodule, "model_config_overrides", None)
    if hook is None:
        return model_cfg
    overrides: Mapping[str, Any] = hook()
    merged = model_cfg.copy()
    with open_dict(merged):
        merged.merge_with(OmegaConf.create(dict(overrides)))
    return merged


def build_data_and_model(cfg: DictConfig) -> tuple[L.LightningDataModule, L.LightningModule]:
    log.info("instantiating datamodule <%s>", cfg.data._target_)
    datamodule = instantiate(cfg.data, _convert_="partial")
    model_cfg = merge_data_into_model_config(cfg.model, datamodule)
    log.info("instantiating model <%s>", model_cfg._target_)
    return datamodule, instantiate(model_cfg)


def metric_value(metrics: Mapping[str, Any], name: str | None) -> float | None:
    """The value a sweeper optimises; a clear error when the recipe never logged it."""
    if not name:
        return None
    if name not in metrics:
        raise KeyError(f"optimized_metric {name!r} was not logged; logged: {sorted(metrics)}")
    value = metrics[name]
    return float(value.item() if hasattr(value, "item") else value)
