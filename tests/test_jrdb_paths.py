"""Every jrdb_* recipe reads its JRDB root from one key (paths.jrdb_root, the download folder)."""

from __future__ import annotations

from pathlib import Path

from omegaconf import OmegaConf
from test_framework_helpers import CONF_DIR, compose_config

JRDB_EXPERIMENTS = sorted(p.stem for p in (CONF_DIR / "experiment").glob("jrdb_*.yaml"))


def _data_root(cfg) -> str:
    data = cfg.data  # the re-id datamodule nests its root under `source`
    return str(data.source.root if OmegaConf.is_dict(data.get("source")) else data.root)


def test_one_key_sets_every_jrdb_recipe_root(tmp_path: Path) -> None:
    assert len(JRDB_EXPERIMENTS) == 6
    for experiment in JRDB_EXPERIMENTS:
        cfg = compose_config(
            tmp_path, [f"experiment={experiment}", "paths.jrdb_root=/datasets/jrdb"]
        )
        OmegaConf.resolve(cfg)
        assert _data_root(cfg) == "/datasets/jrdb/train_dataset_with_activity", experiment
        assert cfg.paths.jrdb_test == "/datasets/jrdb/test_dataset_without_labels"


def test_default_root_and_the_train_root_alone_can_be_given(tmp_path: Path) -> None:
    cfg = compose_config(tmp_path, ["experiment=jrdb_reid", "paths.data_dir=/d"])
    OmegaConf.resolve(cfg)
    assert _data_root(cfg) == "/d/jrdb/train_dataset_with_activity"
    cfg = compose_config(
        tmp_path, ["experiment=jrdb_detector", "paths.jrdb_train=/elsewhere/train"]
    )
    OmegaConf.resolve(cfg)
    assert _data_root(cfg) == "/elsewhere/train"


def test_the_fusion_cache_is_never_inside_the_dataset(tmp_path: Path) -> None:
    cfg = compose_config(
        tmp_path,
        ["experiment=jrdb_fusion", "paths.jrdb_root=/datasets/jrdb", "paths.cache_dir=/scratch/c"],
    )
    OmegaConf.resolve(cfg)
    assert cfg.data.cache_dir == "/scratch/c/fusion/jrdb"
    assert not str(cfg.data.cache_dir).startswith("/datasets/jrdb")
