"""Aligned-ReID model, backbones and weight loading (all offline)."""

from __future__ import annotations

import pytest
import torch
import torchvision

import models.backbones as backbones
from models.backbones import WeightsError, build_backbone, load_weights
from models.registry import BUILDERS, build_model, resolve_builder
from models.reid import AlignedReID, build_reid


@pytest.mark.parametrize("name,channels,stripes", [("mobilenet_v2", 1280, 4), ("resnet18", 512, 8)])
def test_output_shapes(name, channels, stripes):
    torch.manual_seed(0)
    model = AlignedReID(backbone=name, num_classes=5, num_stripes=stripes, local_dim=16).eval()
    out = model(torch.randn(2, 3, 64, 32))
    assert out.global_features.shape == (2, channels)
    assert out.local_features.shape == (2, stripes, 16)
    assert out.logits.shape == (2, 5)
    embedding = model.embed(torch.randn(2, 3, 64, 32))
    torch.testing.assert_close(embedding.norm(dim=1), torch.ones(2))
    assert AlignedReID(backbone=name, num_classes=0).classifier is None


def test_resnet_last_stride_keeps_feature_map_taller():
    x = torch.randn(1, 3, 128, 64)
    assert build_backbone("resnet18", last_stride=1).trunk(x).shape[-2:] == (8, 4)
    assert build_backbone("resnet18", last_stride=2).trunk(x).shape[-2:] == (4, 2)
    assert build_backbone("resnet50", last_stride=1).trunk(x).shape[1:] == (2048, 8, 4)
    assert build_backbone("mobilenet_v2", last_stride=1).trunk(x).shape[1:] == (1280, 8, 4)
    assert build_backbone("mobilenet_v2", last_stride=2).trunk(x).shape[1:] == (1280, 4, 2)
    with pytest.raises(ValueError, match="unknown backbone"):
        build_backbone("vgg")


def test_registry_builds_reid_and_names_kinds():
    assert set(BUILDERS) == {"detector", "reid", "fpointnet", "fusion"}
    assert resolve_builder("reid") is build_reid
    model = build_model("reid", {"backbone": "resnet18", "num_stripes": 4, "local_dim": 8})
    assert isinstance(model, AlignedReID)
    with pytest.raises(KeyError, match="known kinds"):
        resolve_builder("yolo9000")


def test_local_weights_path_loads(tmp_path):
    torch.manual_seed(0)
    source = torchvision.models.mobilenet_v2(weights=None)
    features_only = {k: v for k, v in source.state_dict().items() if k.startswith("features.")}
    torch.save(features_only, tmp_path / "mbv2.pt")
    model = AlignedReID(backbone="mobilenet_v2", weights=str(tmp_path / "mbv2.pt"))
    torch.testing.assert_close(model.trunk[0][0].weight, source.features[0][0].weight)
    from safetensors.torch import save_file

    save_file(features_only, str(tmp_path / "mbv2.safetensors"))
    again = build_backbone("mobilenet_v2", weights=tmp_path / "mbv2.safetensors")
    torch.testing.assert_close(again.trunk[18][0].weight, source.features[18][0].weight)


def test_weights_that_do_not_fit_are_refused(tmp_path):
    torch.save({"features.0.0.weight": torch.zeros(3, 3, 3, 3)}, tmp_path / "bad.pt")
    with pytest.raises(WeightsError, match="shape mismatches"):
        build_backbone("mobilenet_v2", weights=tmp_path / "bad.pt")
    torch.save({"head.weight": torch.zeros(1)}, tmp_path / "other.pt")
    with pytest.raises(WeightsError, match="unknown keys"):
        load_weights(torchvision.models.resnet18(), tmp_path / "other.pt")
    with pytest.raises(WeightsError, match="not found"):
        build_backbone("resnet18", weights=tmp_path / "absent.pt")


def test_named_releases(monkeypatch, tmp_path):
    monkeypatch.setenv("JRMOT_CACHE", str(tmp_path))
    with pytest.raises(WeightsError, match="fetch_weights.py mobilenetv2_imagenet"):
        build_backbone("mobilenet_v2", weights="jrmot:mobilenetv2_imagenet")
    with pytest.raises(WeightsError, match="unknown release"):
        build_backbone("mobilenet_v2", weights="jrmot:nope")
    # a torchvision release resolves by name; its download is replaced by a local state dict
    reference = torchvision.models.resnet18(weights=None)
    seen = []

    def fake_get_state_dict(self, *args, **kwargs):
        seen.append(str(self))
        return reference.state_dict()

    monkeypatch.setattr(torchvision.models.WeightsEnum, "get_state_dict", fake_get_state_dict)
    trunk = build_backbone("resnet18", weights="torchvision:ResNet18_Weights.IMAGENET1K_V1").trunk
    assert seen == ["ResNet18_Weights.IMAGENET1K_V1"]
    torch.testing.assert_close(trunk[0].weight, reference.conv1.weight)
    with pytest.raises(WeightsError, match="unknown torchvision release"):
        backbones.torchvision_release_state_dict("ResNet18_Weights.NOPE")


def test_flat_mobilenet_layout_is_renamed_to_torchvision(tmp_path):
    torch.manual_seed(0)
    reference = torchvision.models.mobilenet_v2(weights=None)
    inverse = {
        1: {v: k for k, v in backbones._FLAT_MBV2_NO_EXPANSION.items()},
        2: {v: k for k, v in backbones._FLAT_MBV2_EXPANSION.items()},
    }
    flat = {}
    for key, value in reference.features.state_dict().items():
        parts = key.split(".")
        if len(parts) > 2 and parts[1] == "conv":
            table = inverse[1] if parts[0] == "1" else inverse[2]
            suffix = ".".join(parts[2:-1])
            key = f"{parts[0]}.conv.{table[suffix]}.{parts[-1]}"
        flat[f"features.{key}"] = value
    assert "features.1.conv.3.weight" in flat and "features.2.conv.7.weight" in flat
    torch.save(flat, tmp_path / "flat.pt")
    trunk = build_backbone("mobilenet_v2", weights=tmp_path / "flat.pt").trunk
    for key, value in reference.features.state_dict().items():
        torch.testing.assert_close(trunk.state_dict()[key], value)


def test_cached_mobilenet_release_loads_when_present():
    path = (
        backbones.weights_cache_dir() / backbones.OFFLINE_RELEASES["mobilenetv2_imagenet"].filename
    )
    if not path.is_file():
        pytest.skip(f"{path} absent (python scripts/fetch_weights.py mobilenetv2_imagenet)")
    model = build_reid(weights="jrmot:mobilenetv2_imagenet")
    state = torch.load(path, weights_only=True)
    torch.testing.assert_close(model.trunk[0][0].weight, state["features.0.0.weight"])
    torch.testing.assert_close(model.trunk[1].conv[1].weight, state["features.1.conv.3.weight"])
    torch.testing.assert_close(
        model.trunk[17].conv[3].running_var, state["features.17.conv.7.running_var"]
    )
