"""Callbacks of the training framework."""

from __future__ import annotations

import json
import os
from pathlib import Path

import lightning as L
from lightning.pytorch.callbacks import Callback


class RunDirectory(Callback):
    """One output folder per run that every rank agrees on: rank 0's choice is broadcast, and
    each rank records ``run_info_rank<r>.json`` there (its own folder, the agreed one, world
    size) so a multi-node run can be checked afterwards.

    output_dir: this process's idea of the run folder (``${paths.output_dir}``).
    """

    def __init__(self, output_dir: str) -> None:
        self.output_dir = str(Path(output_dir).resolve())
        self.agreed_dir: str | None = None

    def setup(self, trainer: L.Trainer, pl_module: L.LightningModule, stage: str) -> None:
        if self.agreed_dir is not None:
            return
        self.agreed_dir = trainer.strategy.broadcast(self.output_dir, src=0)
        info = {
            "global_rank": trainer.global_rank,
            "world_size": trainer.world_size,
            "local_output_dir": self.output_dir,
            "agreed_output_dir": self.agreed_dir,
            "pid": os.getpid(),
        }
        path = Path(self.agreed_dir) / f"run_info_rank{trainer.global_rank}.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(info, indent=2) + "\n")
        trainer.strategy.barrier("run_directory")
