"""The Slurm batch script and the run folder every node agrees on (no Slurm needed)."""

from __future__ import annotations

import os
import stat
import subprocess
from pathlib import Path

from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

PROJECT_ROOT = Path(__file__).resolve().parents[1]
CONF_DIR = PROJECT_ROOT / "conf"


def _executable(path: Path, text: str) -> Path:
    path.write_text(text)
    path.chmod(path.stat().st_mode | stat.S_IEXEC)
    return path


def test_sbatch_script_passes_slurm_layout_and_one_run_id(tmp_path):
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    # srun runs the command twice (two "tasks"); the fake python prints what it was given
    _executable(bin_dir / "srun", '#!/usr/bin/env bash\nshift\n"$@"\n"$@"\n')
    fake_python = _executable(
        tmp_path / "python", '#!/usr/bin/env bash\necho "RUN_ID=$JRMOT_RUN_ID ARGS=$*"\n'
    )
    env = {
        **os.environ,
        "PATH": f"{bin_dir}:{os.environ['PATH']}",
        "PYTHON": str(fake_python),
        "SLURM_SUBMIT_DIR": str(tmp_path),
        "SLURM_JOB_ID": "77",
        "SLURM_JOB_NUM_NODES": "2",
        "SLURM_NTASKS_PER_NODE": "4(x2)",
    }
    env.pop("JRMOT_RUN_ID", None)
    done = subprocess.run(
        ["bash", str(PROJECT_ROOT / "scripts" / "slurm" / "train.sbatch"), "experiment=jrdb_reid"],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    lines = [line for line in done.stdout.splitlines() if line.startswith("RUN_ID=")]
    assert len(lines) == 2 and lines[0] == lines[1]
    assert lines[0].startswith("RUN_ID=") and lines[0].split()[0].endswith("_job77")
    assert (
        "ARGS=-m jrmot_train.train trainer=ddp trainer.num_nodes=2 trainer.devices=4 "
        "experiment=jrdb_reid"
    ) in lines[0]


def test_run_id_fixes_the_run_folder(monkeypatch):
    monkeypatch.setenv("JRMOT_RUN_ID", "job42")
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("train.yaml", overrides=["experiment=sample_reid"], return_hydra_config=True)
    cfg.hydra.job.name = "train"
    assert cfg.hydra.run.dir == f"{cfg.paths.log_dir}/sample_reid/train/job42"
