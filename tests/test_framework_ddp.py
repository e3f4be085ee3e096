"""DDP simulated on the CPU (two gloo processes): trains, and all ranks agree on one run folder."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

PROJECT_ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_ddp_sim_trains_in_one_run_folder(tmp_path):
    run_dir = tmp_path / "run"
    env = {**os.environ, "OMP_NUM_THREADS": "1", "JRMOT_LOGS": str(tmp_path / "logs")}
    command = [
        sys.executable,
        "-m",
        "jrmot_train.train",
        "experiment=synthetic_reid",
        "trainer=ddp_sim",
        "trainer.max_epochs=1",
        "print_config=false",
        "~callbacks.rich_progress_bar",
        f"hydra.run.dir={run_dir}",
    ]
    done = subprocess.run(
        command, cwd=PROJECT_ROOT, env=env, capture_output=True, text=True, timeout=400
    )
    assert done.returncode == 0, done.stderr[-3000:]
    infos = [json.loads((run_dir / f"run_info_rank{r}.json").read_text()) for r in (0, 1)]
    assert [i["global_rank"] for i in infos] == [0, 1]
    assert {i["world_size"] for i in infos} == {2}
    assert {i["agreed_output_dir"] for i in infos} == {str(run_dir.resolve())}
    assert infos[0]["pid"] != infos[1]["pid"]
    assert (run_dir / "checkpoints" / "last.ckpt").is_file()
    assert not (tmp_path / "logs").exists()  # no rank invented a folder of its own
