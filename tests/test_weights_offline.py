"""A named torchvision release that cannot be downloaded (offline) gives an error naming the
offline options (a local weights file, or weights=null), not a bare URLError."""

from __future__ import annotations

import urllib.error

import pytest
import torchvision.models._api as torchvision_api

from models.backbones import WeightsError, build_backbone
from models.detection.rcnn import build_rcnn


@pytest.fixture
def offline(monkeypatch):
    calls = []

    def no_network(url, *args, **kwargs):
        calls.append(url)
        raise urllib.error.URLError("[Errno -3] Temporary failure in name resolution")

    # where torchvision's WeightsEnum.get_state_dict fetches a release (through torch hub)
    monkeypatch.setattr(torchvision_api, "load_state_dict_from_url", no_network)
    return calls


def test_reid_backbone_release_offline_names_the_offline_options(offline):
    with pytest.raises(WeightsError) as caught:
        build_backbone("resnet18", weights="torchvision:ResNet18_Weights.IMAGENET1K_V1")
    message = str(caught.value)
    assert "'ResNet18_Weights.IMAGENET1K_V1' could not be downloaded" in message
    assert "Temporary failure in name resolution" in message
    assert "model.net.weights=/path/to/file.pth" in message and "weights=null" in message
    assert isinstance(caught.value.__cause__, urllib.error.URLError)
    assert len(offline) == 1 and offline[0].startswith("https://")


def test_detector_backbone_release_offline_names_the_offline_options(offline):
    with pytest.raises(WeightsError, match=r"MobileNet_V3_Large_Weights.IMAGENET1K_V1' could not"):
        build_rcnn(weights_backbone="torchvision:MobileNet_V3_Large_Weights.IMAGENET1K_V1")
    assert len(offline) == 1


def test_other_os_errors_pass_through_when_nothing_is_downloaded(tmp_path):
    with pytest.raises(WeightsError, match="weights file not found"):
        build_backbone("resnet18", weights=tmp_path / "missing.pth")
