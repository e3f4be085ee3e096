"""The training framework end to end on tiny configs: fast_dev_run, resume, export round trip,
multirun, config composition. (The DDP simulation is in test_framework_ddp.py.)"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
import yaml
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from jrmot_train.evaluate import evaluate
from jrmot_train.export import ExportError, export, load_module
from jrmot_train.train import train
from models.bundle import load_bundle
from tests.test_framework_helpers import CONF_DIR, compose_config

PROJECT_ROOT = Path(__file__).resolve().parents[1]
BASE = ["experiment=synthetic_reid", "print_config=false"]
TINY = [*BASE, "~callbacks.rich_progress_bar"]


@pytest.fixture(autouse=True)
def one_thread():
    # Near-tied distances of barely trained models rank differently under other thread counts.
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)


def test_fast_dev_run(tmp_path):
    metrics, objects = train(compose_config(tmp_path, [*BASE, "debug=fast_dev_run"]))
    assert objects["trainer"].global_step == 1
    assert {"train/loss", "val/rank1", "val/mAP"} <= set(metrics)


def test_every_experiment_and_debug_preset_composes(tmp_path):
    for experiment in sorted(p.stem for p in (CONF_DIR / "experiment").glob("*.yaml")):
        cfg = compose_config(tmp_path, [f"experiment={experiment}"])
        assert cfg.model._target_ and cfg.data._target_ and cfg.optimized_metric
    for debug in ["fast_dev_run", "overfit", "limit", "profiler"]:
        cfg = compose_config(tmp_path, ["experiment=sample_reid", f"debug={debug}"])
        assert cfg.trainer.max_epochs >= 1 and cfg.task_name == "debug"
    cfg = compose_config(tmp_path, ["experiment=jrdb_reid", "trainer=ddp"])
    assert cfg.trainer.strategy == "ddp" and cfg.trainer.use_distributed_sampler is False


def test_train_then_resume_continues_exactly(tmp_path):
    full, full_objects = train(compose_config(tmp_path / "full", [*TINY, "trainer.max_epochs=2"]))
    first, _ = train(compose_config(tmp_path / "first", [*TINY, "trainer.max_epochs=1"]))
    last = tmp_path / "first" / "checkpoints" / "last.ckpt"
    assert last.is_file()
    resumed, resumed_objects = train(
        compose_config(tmp_path / "resumed", [*TINY, "trainer.max_epochs=2", f"ckpt_path={last}"])
    )
    assert resumed_objects["trainer"].global_step == full_objects["trainer"].global_step == 12
    assert float(resumed["val/mAP"]) == pytest.approx(float(full["val/mAP"]), abs=1e-4)
    assert float(resumed["train/loss"]) == pytest.approx(float(full["train/loss"]), rel=1e-4)
    for key, value in full_objects["model"].state_dict().items():
        torch.testing.assert_close(
            resumed_objects["model"].state_dict()[key], value, atol=1e-5, rtol=1e-4
        )
    assert (tmp_path / "full" / "run_info_rank0.json").is_file()
    events = EventAccumulator(str(tmp_path / "full" / "tensorboard"))
    events.Reload()
    assert "val/rankings" in events.Tags()["images"] and "train/loss" in events.Tags()["scalars"]


def test_export_round_trip(tmp_path):
    _, objects = train(compose_config(tmp_path / "run", [*TINY, "trainer.max_epochs=1"]))
    ckpt = tmp_path / "run" / "checkpoints" / "last.ckpt"
    export([ckpt], tmp_path / "bundle")
    bundle = load_bundle(tmp_path / "bundle")
    entry = bundle.entry("reid")
    assert entry.config["num_classes"] == 0 and entry.config["weights"] is None
    assert entry.normalisation["input_hw"] == [64, 32]
    assert set(entry.metrics) == {"val/rank1", "val/mAP"}
    deployed = bundle.model("reid")
    trained = load_module(ckpt).net
    x = torch.randn(3, 3, 64, 32)
    torch.testing.assert_close(deployed.embed(x), trained.embed(x), rtol=0, atol=0)
    torch.testing.assert_close(
        deployed.embed(x), objects["model"].net.eval().embed(x), rtol=0, atol=0
    )
    # jrmot-evaluate on the same checkpoint reproduces the metrics recorded at training time
    cfg = compose_config(
        tmp_path / "eval",
        ["experiment=synthetic_reid", f"ckpt_path={ckpt}"],
        config_name="eval.yaml",
    )
    evaluated = evaluate(cfg)
    assert evaluated["val/mAP"] == pytest.approx(entry.metrics["val/mAP"], abs=1e-6)
    assert (tmp_path / "eval" / "metrics.json").is_file()
    with pytest.raises(ExportError, match="not found"):
        export([tmp_path / "absent.ckpt"], tmp_path / "bundle")


def test_optuna_search_space_names_real_keys(tmp_path):
    """The Optuna plugin is an optional extra; check its search space against the real config."""
    search = yaml.safe_load((CONF_DIR / "hparams_search" / "reid_optuna.yaml").read_text())
    cfg = compose_config(tmp_path, ["experiment=sample_reid"])
    for key in search["hydra"]["sweeper"]["params"]:
        node = cfg
        for part in key.split("."):
            assert part in node, f"hparams_search/reid_optuna.yaml: {key} is not a config key"
            node = node[part]
    assert search["optimized_metric"] == cfg.optimized_metric


@pytest.mark.slow
def test_multirun_of_two_values(tmp_path):
    env = {
        **os.environ,
        "OMP_NUM_THREADS": "1",
        "JRMOT_LOGS": str(tmp_path),
        "JRMOT_RUN_ID": "sweep",
    }
    command = [
        sys.executable,
        "-m",
        "jrmot_train.train",
        "-m",
        "experiment=synthetic_reid",
        "debug=fast_dev_run",
        "print_config=false",
        "model.optimizer.lr=0.001,0.0001",
    ]
    done = subprocess.run(
        command, cwd=PROJECT_ROOT, env=env, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr[-3000:]
    sweep = tmp_path / "debug" / "train_multirun" / "sweep"
    values = sorted(
        yaml.safe_load((sweep / str(i) / ".hydra" / "overrides.yaml").read_text())[-1]
        for i in (0, 1)
    )
    assert values == ["model.optimizer.lr=0.0001", "model.optimizer.lr=0.001"]
    assert all(
        (sweep / str(i) / "train.log").read_text().count("instantiating trainer") == 1
        for i in (0, 1)
    )


def test_plain_config_resolves_nodes_and_passes_plain_values() -> None:
    from omegaconf import OmegaConf

    from jrmot_train.modules.base import plain_config

    node = OmegaConf.create({"a": 2, "b": "${a}", "c": [1, {"d": "${a}"}]})
    plain = plain_config(node)
    assert plain == {"a": 2, "b": 2, "c": [1, {"d": 2}]}
    assert type(plain) is dict and type(plain["c"]) is list
    assert plain_config(OmegaConf.create([1, "${0}"])) == [1, 1]
    given = {"x": 1}
    assert plain_config(given) is given and plain_config(None) is None
