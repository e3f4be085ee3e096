"""Checkpoint saves are atomic on any filesystem, and last.ckpt is written at epoch ends only.

The crash tests model a run folder on another filesystem than the temp dir (Slurm scratch):
renames across folders fail with EXDEV, so a writer that stages in the temp dir must copy,
and a kill lands in the middle of that copy or of the serialisation.
"""

from __future__ import annotations

import errno
import os
import shutil
import tempfile

import pytest
import torch
from hydra.utils import instantiate

from jrmot_train.callbacks import AtomicCheckpointIO
from jrmot_train.train import train
from tests.test_framework_helpers import compose_config

TINY = ["experiment=synthetic_reid", "print_config=false", "~callbacks.rich_progress_bar"]


class Killed(BaseException):
    """The process dying mid-save (not an Exception: nothing is meant to handle it)."""


@pytest.fixture
def trainer_io(tmp_path):
    """The CheckpointIO the configured Trainer writes with."""
    cfg = compose_config(tmp_path / "run", TINY)
    trainer = instantiate(cfg.trainer, logger=False, callbacks=[], enable_progress_bar=False)
    return trainer.strategy.checkpoint_io


@pytest.fixture
def other_filesystem(tmp_path, monkeypatch):
    """The system temp dir on another filesystem: no rename between folders."""
    systmp = tmp_path / "systmp"
    systmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(systmp))
    for name in ("rename", "replace"):
        real = getattr(os, name)

        def cross_device(src, dst, *a, _real=real, **k):
            if os.path.dirname(os.path.abspath(src)) != os.path.dirname(os.path.abspath(dst)):
                raise OSError(errno.EXDEV, "Invalid cross-device link", str(src))
            return _real(src, dst, *a, **k)

        monkeypatch.setattr(os, name, cross_device)
    return systmp


def _kill_during_copy(monkeypatch):
    def half_copy(src, dst, *a, **k):
        with open(src, "rb") as f, open(dst, "wb") as g:
            g.write(f.read()[:100])
        raise Killed

    monkeypatch.setattr(shutil, "copyfile", half_copy)


def _kill_during_serialisation(monkeypatch):
    def half_save(obj, f, *a, **k):
        f.write(b"\x80\x02partial checkpoint bytes")
        raise Killed

    monkeypatch.setattr(torch, "save", half_save)


@pytest.mark.parametrize("kill", [_kill_during_copy, _kill_during_serialisation])
def test_a_kill_mid_save_keeps_the_previous_last_ckpt_whole(
    trainer_io, other_filesystem, tmp_path, monkeypatch, kill
):
    assert isinstance(trainer_io, AtomicCheckpointIO)
    folder = tmp_path / "run" / "checkpoints"
    last = folder / "last.ckpt"
    old = {"epoch": 3, "state_dict": {"w": torch.arange(6.0)}}
    trainer_io.save_checkpoint(old, last)
    new = {"epoch": 4, "state_dict": {"w": torch.ones(6)}}
    kill(monkeypatch)
    try:
        trainer_io.save_checkpoint(new, last)
        killed = False
    except Killed:
        killed = True
    monkeypatch.undo()
    loaded = torch.load(last, weights_only=False)
    expected = old if killed else new
    assert loaded["epoch"] == expected["epoch"]
    torch.testing.assert_close(loaded["state_dict"]["w"], expected["state_dict"]["w"])
    assert sorted(p.name for p in folder.iterdir()) == ["last.ckpt"]
    assert list(other_filesystem.iterdir()) == []


def test_a_save_replaces_the_file_with_the_usual_permissions(tmp_path):
    path = tmp_path / "c" / "last.ckpt"
    io = AtomicCheckpointIO()
    io.save_checkpoint({"a": 1}, path)
    io.save_checkpoint({"a": 2}, path)
    assert torch.load(path, weights_only=False) == {"a": 2}
    mask = os.umask(0o022)
    os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~mask
    assert sorted(p.name for p in path.parent.iterdir()) == ["last.ckpt"]


def test_last_ckpt_is_saved_at_epoch_ends_only_and_resumes_exactly(tmp_path, monkeypatch):
    """With a validation every half epoch, last.ckpt still holds epoch ends only (global steps
    6, 12: synthetic_reid has 6 batches an epoch), and resuming from it equals the unbroken run."""
    torch.set_num_threads(1)
    saves: list[tuple[str, int]] = []
    real_save = AtomicCheckpointIO.save_checkpoint

    def spy(self, checkpoint, path, storage_options=None):
        saves.append((os.path.basename(path), int(checkpoint["global_step"])))
        return real_save(self, checkpoint, path, storage_options)

    monkeypatch.setattr(AtomicCheckpointIO, "save_checkpoint", spy)
    half = "+trainer.val_check_interval=0.5"
    full, full_objects = train(
        compose_config(tmp_path / "full", [*TINY, half, "trainer.max_epochs=2"])
    )
    assert [step for name, step in saves if name == "last.ckpt"] == [6, 12]
    train(compose_config(tmp_path / "first", [*TINY, half, "trainer.max_epochs=1"]))
    last = tmp_path / "first" / "checkpoints" / "last.ckpt"
    resumed, resumed_objects = train(
        compose_config(
            tmp_path / "resumed", [*TINY, half, "trainer.max_epochs=2", f"ckpt_path={last}"]
        )
    )
    assert resumed_objects["trainer"].global_step == 12
    assert float(resumed["train/loss"]) == pytest.approx(float(full["train/loss"]), rel=1e-4)
    for key, value in full_objects["model"].state_dict().items():
        torch.testing.assert_close(
            resumed_objects["model"].state_dict()[key], value, atol=1e-5, rtol=1e-4
        )
