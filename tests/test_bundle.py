"""The export bundle: round trip, merge, and refusal of changed or foreign bundles."""

from __future__ import annotations

import json

import pytest
import torch

from models.bundle import SCHEMA_VERSION, BundleError, ExportArtifact, load_bundle, write_bundle
from models.reid import build_reid

CONFIG = {
    "backbone": "mobilenet_v2",
    "num_classes": 0,
    "num_stripes": 4,
    "local_dim": 8,
    "weights": None,
}


def _artifact(name: str = "reid", seed: int = 0) -> tuple[ExportArtifact, torch.nn.Module]:
    torch.manual_seed(seed)
    model = build_reid(**CONFIG).eval()
    artifact = ExportArtifact(
        name=name,
        kind="reid",
        config=CONFIG,
        state_dict=model.state_dict(),
        normalisation={"mean": [0.5] * 3, "std": [0.25] * 3, "input_hw": [64, 32]},
        class_names=("pedestrian",),
        metrics={"val/mAP": 0.5},
    )
    return artifact, model


def test_round_trip_gives_the_same_outputs(tmp_path):
    artifact, model = _artifact()
    write_bundle(tmp_path / "bundle", [artifact], source_checkpoint="run/last.ckpt")
    bundle = load_bundle(tmp_path / "bundle")
    loaded = bundle.model("reid")
    assert not loaded.training
    x = torch.randn(2, 3, 64, 32)
    torch.testing.assert_close(loaded.embed(x), model.embed(x), rtol=0, atol=0)
    entry = bundle.entry("reid")
    assert entry.metrics == {"val/mAP": 0.5} and entry.class_names == ("pedestrian",)
    assert entry.source_checkpoint == "run/last.ckpt" and entry.normalisation["input_hw"] == [
        64,
        32,
    ]
    manifest = json.loads((tmp_path / "bundle" / "manifest.json").read_text())
    assert (
        manifest["schema_version"] == SCHEMA_VERSION
        and len(manifest["models"]["reid"]["sha256"]) == 64
    )


def test_merge_keeps_other_models_and_replaces_same_name(tmp_path):
    first, _ = _artifact("reid", seed=0)
    vehicle, vehicle_model = _artifact("reid_vehicle", seed=1)
    write_bundle(tmp_path / "b", [first])
    write_bundle(tmp_path / "b", [vehicle])
    assert load_bundle(tmp_path / "b").names == ["reid", "reid_vehicle"]
    replacement, replacement_model = _artifact("reid", seed=2)
    write_bundle(tmp_path / "b", [replacement])
    bundle = load_bundle(tmp_path / "b")
    x = torch.randn(1, 3, 64, 32)
    torch.testing.assert_close(bundle.model("reid").embed(x), replacement_model.embed(x))
    torch.testing.assert_close(bundle.model("reid_vehicle").embed(x), vehicle_model.embed(x))
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp folders left


def test_refuses_changed_weights(tmp_path):
    artifact, _ = _artifact()
    write_bundle(tmp_path / "b", [artifact])
    weights = tmp_path / "b" / "reid.safetensors"
    data = bytearray(weights.read_bytes())
    data[-1] ^= 0xFF
    weights.write_bytes(bytes(data))
    with pytest.raises(BundleError, match="sha256 .* does not match"):
        load_bundle(tmp_path / "b")
    weights.unlink()
    with pytest.raises(BundleError, match="missing"):
        load_bundle(tmp_path / "b")


def test_refuses_other_schema_and_bad_manifests(tmp_path):
    artifact, _ = _artifact()
    write_bundle(tmp_path / "b", [artifact])
    manifest_path = tmp_path / "b" / "manifest.json"
    manifest = json.loads(manifest_path.read_text())
    manifest["schema_version"] = SCHEMA_VERSION + 1
    manifest_path.write_text(json.dumps(manifest))
    with pytest.raises(BundleError, match="schema_version 2, this code reads 1"):
        load_bundle(tmp_path / "b")
    manifest_path.write_text("{not json")
    with pytest.raises(BundleError, match="invalid JSON at line 1"):
        load_bundle(tmp_path / "b")
    with pytest.raises(BundleError, match="no manifest.json"):
        load_bundle(tmp_path)


def test_refuses_weights_that_do_not_fit_the_config(tmp_path):
    artifact, _ = _artifact()
    wrong = ExportArtifact("reid", "reid", {**CONFIG, "local_dim": 16}, artifact.state_dict)
    write_bundle(tmp_path / "b", [wrong])
    with pytest.raises(BundleError, match="do not fit"):
        load_bundle(tmp_path / "b").model("reid")
    with pytest.raises(BundleError, match="no model 'detector'"):
        load_bundle(tmp_path / "b").model("detector")


def test_failed_write_leaves_the_old_bundle(tmp_path):
    artifact, _ = _artifact()
    write_bundle(tmp_path / "b", [artifact])
    before = (tmp_path / "b" / "manifest.json").read_text()
    bad = ExportArtifact("other", "reid", {"not_json": object()}, artifact.state_dict)
    with pytest.raises(BundleError, match="not JSON-serialisable"):
        write_bundle(tmp_path / "b", [bad])
    assert (tmp_path / "b" / "manifest.json").read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b"]
    with pytest.raises(BundleError, match="duplicate"):
        write_bundle(tmp_path / "c", [artifact, artifact])


def test_writes_into_an_empty_folder_but_never_over_a_foreign_one(tmp_path):
    artifact, _ = _artifact()
    (tmp_path / "empty").mkdir()
    write_bundle(tmp_path / "empty", [artifact])
    assert load_bundle(tmp_path / "empty").names == ["reid"]
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "notes.txt").write_text("mine")
    with pytest.raises(BundleError, match="no manifest.json"):
        write_bundle(tmp_path / "foreign", [artifact])
    assert (tmp_path / "foreign" / "notes.txt").read_text() == "mine"
