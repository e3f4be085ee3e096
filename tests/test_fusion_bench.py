"""scripts/bench_3d.py's fusion-only mode on saved feature caches."""

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from datamodules.fusion_features import FeatureCache

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "bench_3d.py"


def _bench():
    spec = importlib.util.spec_from_file_location("bench_3d", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _cache(rng, n_ids=8, n_frames=4):
    ids = np.repeat(np.arange(n_ids), n_frames)
    centres2d, centres3d = rng.random((n_ids, 6)), rng.random((n_ids, 5))
    return FeatureCache(
        f2d=(centres2d[ids] + 0.3 * rng.random((len(ids), 6))).astype(np.float32),
        f3d=(centres3d[ids] + 0.3 * rng.random((len(ids), 5))).astype(np.float32),
        identity=np.array([f"p{i}" for i in ids]),
        frame=np.array([f"{f:06d}" for f in np.tile(np.arange(n_frames), n_ids)]),
        sequence=np.array(["s"] * len(ids)),
        has_3d=np.ones(len(ids), dtype=bool),
    )


def test_fusion_only_on_caches_untrained_residual_scores_exactly_the_2d_feature(tmp_path, capsys):
    rng = np.random.default_rng(0)
    for split in ("train", "val", "test"):
        _cache(rng).save(tmp_path / f"{split}.npz")
    bench = _bench()
    assert bench.main(["--caches", str(tmp_path), "--fusion-epochs", "0", "--fusion-p", "4"]) == 0
    out = json.loads(capsys.readouterr().out)["fusion"]
    assert out["training"]["steps"] == 0 and out["training"]["config"]["residual"] == "inputs"
    for split in ("val", "test"):
        r = out["retrieval"][split]
        assert r["fused"] == r["2d_only"] and r["detections"] == 32
    assert bench.main(["--caches", str(tmp_path), "--fusion-epochs", "2", "--fusion-p", "4"]) == 0
    trained = json.loads(capsys.readouterr().out)["fusion"]
    assert trained["training"]["steps"] == 4


def test_fusion_only_names_the_missing_split(tmp_path):
    _cache(np.random.default_rng(1)).save(tmp_path / "train.npz")
    with pytest.raises(FileNotFoundError, match=r"split val: .*val\.npz"):
        _bench().main(["--caches", str(tmp_path)])
