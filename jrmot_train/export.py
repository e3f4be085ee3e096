"""Checkpoint(s) -> deployment bundle: ``python -m jrmot_train.export ckpt_paths=[A.ckpt]
bundle_dir=bundle`` (console: jrmot-export). Merges into an existing bundle.

Needs only the checkpoints: the LightningModule class is recorded in each checkpoint by
``ExportableModule`` and its hyperparameters rebuild it.
"""

from __future__ import annotations

import importlib
import logging
from collections.abc import Sequence
from pathlib import Path

import hydra
import torch
from omegaconf import DictConfig

from conf import HYDRA_CONFIG_PATH
from jrmot_train.modules.base import CLASS_KEY, ExportableModule
from models.bundle import ExportArtifact, write_bundle

log = logging.getLogger(__name__)


class ExportError(ValueError):
    """A checkpoint that cannot be exported."""


def load_module(ckpt_path: str | Path) -> ExportableModule:
    """The LightningModule of a checkpoint written by this project's training, on the CPU."""
    ckpt_path = Path(ckpt_path)
    if not ckpt_path.is_file():
        raise ExportError(f"{ckpt_path}: checkpoint not found")
    # Our own training checkpoint (it holds optimizer partials): a full unpickle is intended.
    checkpoint = torch.load(ckpt_path, map_location="cpu", weights_only=False)
    class_path = checkpoint.get(CLASS_KEY)
    if not class_path:
        raise ExportError(f"{ckpt_path}: field {CLASS_KEY!r} missing; not written by jrmot-train")
    module_name, _, qualname = class_path.partition(":")
    cls = getattr(importlib.import_module(module_name), qualname)
    module = cls.load_from_checkpoint(ckpt_path, map_location="cpu", weights_only=False)
    return module.eval()


def artifacts_of(module: ExportableModule) -> list[ExportArtifact]:
    produced = module.export_artifact()
    return list(produced) if isinstance(produced, list | tuple) else [produced]


def export(ckpt_paths: Sequence[str | Path], bundle_dir: str | Path) -> Path:
    """Export every checkpoint's artifacts into ``bundle_dir`` (one atomic write per checkpoint)."""
    if not ckpt_paths:
        raise ExportError("no checkpoints given (ckpt_paths=[...])")
    for ckpt in ckpt_paths:
        artifacts = artifacts_of(load_module(ckpt))
        write_bundle(bundle_dir, artifacts, source_checkpoint=Path(ckpt).resolve())
        log.info("exported %s from %s into %s", [a.name for a in artifacts], ckpt, bundle_dir)
    return Path(bundle_dir)


@hydra.main(version_base="1.3", config_path=HYDRA_CONFIG_PATH, config_name="export.yaml")
def main(cfg: DictConfig) -> None:
    paths = list(cfg.ckpt_paths or ([cfg.ckpt_path] if cfg.get("ckpt_path") else []))
    bundle = export(paths, cfg.bundle_dir)
    print(f"bundle written to {bundle.resolve()}")


if __name__ == "__main__":
    main()
