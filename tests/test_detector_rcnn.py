"""torchvision R-CNN wrappers build offline, train, and load local weights."""

from __future__ import annotations

import pytest
import torch

from models.detection import build_detector
from models.detection.rcnn import box_masks

SMALL = {"min_size": 96, "max_size": 192}


def _target() -> dict[str, torch.Tensor]:
    return {"boxes": torch.tensor([[10.0, 8, 30, 60]]), "labels": torch.tensor([1])}


@pytest.mark.parametrize(
    ("arch", "backbone"),
    [("fasterrcnn", "mobilenet_v3_large_320"), ("maskrcnn", "mobilenet_v3_large_320")],
)
def test_builds_offline_and_trains_one_step(arch: str, backbone: str) -> None:
    torch.manual_seed(0)
    model = build_detector(family="rcnn", arch=arch, backbone=backbone, **SMALL)
    assert model.person_label == 1
    model.train()
    losses = model([torch.rand(3, 64, 96)], [_target()])
    expected = {"loss_classifier", "loss_box_reg", "loss_objectness", "loss_rpn_box_reg"}
    assert expected <= set(losses) and ("loss_mask" in losses) == (arch == "maskrcnn")
    sum(losses.values()).backward()
    model.eval()
    with torch.no_grad():
        out = model([torch.rand(3, 64, 96)])[0]
    assert set(out) == {"boxes", "scores", "labels"}


def test_local_weights_path_round_trip(tmp_path) -> None:
    torch.manual_seed(1)
    a = build_detector(family="rcnn", **SMALL).eval()
    path = tmp_path / "frcnn.pt"
    torch.save(a.model.state_dict(), path)  # a bare torchvision state dict
    b = build_detector(family="rcnn", weights=str(path), **SMALL).eval()
    x = [torch.rand(3, 64, 96)]
    with torch.no_grad():
        torch.testing.assert_close(a.model.backbone(x[0][None]), b.model.backbone(x[0][None]))
    with pytest.raises(FileNotFoundError, match="missing.pt"):
        build_detector(family="rcnn", weights=str(tmp_path / "missing.pt"), **SMALL)


def test_named_release_goes_to_torchvision() -> None:
    # a named release is handed to torchvision's weight enums (unknown names fail there)
    with pytest.raises((ValueError, KeyError), match="NO_SUCH_RELEASE"):
        build_detector(family="rcnn", weights="torchvision:NO_SUCH_RELEASE", **SMALL)


def test_box_masks_fill_boxes() -> None:
    m = box_masks(torch.tensor([[1.0, 0, 3, 2]]), 3, 4)
    assert m.tolist() == [[[0, 1, 1, 0], [0, 1, 1, 0], [0, 0, 0, 0]]]


def test_unknown_family_and_backbone() -> None:
    with pytest.raises(ValueError, match="family"):
        build_detector(family="ssd")
    with pytest.raises(ValueError, match="backbones"):
        build_detector(family="rcnn", backbone="vgg")


def test_named_backbone_release_loads_from_the_torch_hub_cache(tmp_path, monkeypatch) -> None:
    # offline stand-in for a downloaded release: a file of the release's name in torch hub's
    # cache is what torchvision reads before it would download
    import torchvision

    monkeypatch.setenv("TORCH_HOME", str(tmp_path))
    torch.manual_seed(4)
    reference = torchvision.models.mobilenet_v3_large()
    url = torchvision.models.MobileNet_V3_Large_Weights.IMAGENET1K_V1.url
    cache = tmp_path / "hub" / "checkpoints"
    cache.mkdir(parents=True)
    torch.save(reference.state_dict(), cache / url.rsplit("/", 1)[1])
    model = build_detector(
        family="rcnn",
        weights_backbone="torchvision:MobileNet_V3_Large_Weights.IMAGENET1K_V1",
        **SMALL,
    )
    first_conv = model.model.backbone.body["0"][0].weight
    torch.testing.assert_close(first_conv, reference.features[0][0].weight)
