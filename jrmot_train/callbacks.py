"""Callbacks of the training framework, and the checkpoint writer the Trainer is given."""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import lightning as L
import torch
from lightning.pytorch.callbacks import Callback
from lightning.pytorch.plugins.io import TorchCheckpointIO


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


class AtomicCheckpointIO(TorchCheckpointIO):
    """Checkpoint saves that a kill cannot truncate, on any local filesystem.

    The checkpoint is written to a temporary ``.<name>.<random>.tmp`` in the target's own
    folder, flushed and fsynced, then ``os.replace``d over the target (and the folder fsynced),
    so the previous ``last.ckpt`` stays whole until the new one is. Lightning's own writer
    stages the file in the system temp dir and moves it across; where the run folder is on
    another filesystem (Slurm scratch) that move is a copy, and a kill during it leaves a
    truncated checkpoint and no previous one. A kill (SIGKILL) between write and rename can
    leave the temporary file behind: it is never read, and safe to delete.

    Paths with a URL scheme (``s3://``) go to Lightning's writer unchanged. Loading is
    ``TorchCheckpointIO``'s.
    """

    def save_checkpoint(
        self, checkpoint: dict[str, Any], path: Any, storage_options: Any | None = None
    ) -> None:
        if "://" in str(path):
            super().save_checkpoint(checkpoint, path, storage_options)
            return
        if storage_options is not None:
            raise TypeError(f"{type(self).__name__}: storage_options are not supported")
        target = Path(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
        try:
            with os.fdopen(fd, "wb") as f:
                os.fchmod(f.fileno(), 0o666 & ~_umask())  # mkstemp's 0600 -> the usual mode
                torch.save(checkpoint, f)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, target)
        except BaseException:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
            raise
        _fsync_dir(target.parent)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _fsync_dir(folder: Path) -> None:
    """Make a rename in ``folder`` durable (a no-op where folders cannot be opened)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
