"""build_block's argument checks that back its types: appearance names, the F-PointNet model."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import pytest
import torch

from tracking.pipeline.bundle_stages import build_block
from tracking.pipeline.detection_block import PipelineError
from tracking.pipeline.reference import ConcatFusion, FrustumCentroidEstimator, LabelDetector

MODEL_FREE = {"detector": "labels", "reid": "histogram", "box3d": "centroid", "fusion": "concat"}


@pytest.mark.parametrize("appearance", ["fused", "reid", "f3d"])
def test_model_free_block_keeps_the_appearance(appearance):
    block = build_block(None, appearance=appearance, **MODEL_FREE)
    assert block.appearance == appearance
    assert isinstance(block.detector, LabelDetector)
    assert isinstance(block.box_estimator, FrustumCentroidEstimator)
    assert isinstance(block.fusion, ConcatFusion) == (appearance == "fused")


def test_unknown_appearance_is_refused():
    with pytest.raises(PipelineError, match=r"appearance: 'fusd' is not one of"):
        build_block(None, appearance="fusd", **MODEL_FREE)


class _FakeBundle:
    """One 'fpointnet' entry whose model is not an FPointNet (a bundle built by other code)."""

    directory = Path("fake_bundle")
    names = ["fp"]

    def entry(self, name):
        return SimpleNamespace(kind="fpointnet", class_names=(), normalisation={})

    def model(self, name, device="cpu"):
        return torch.nn.Linear(2, 2)


def test_fpointnet_entry_must_build_an_fpointnet(monkeypatch):
    monkeypatch.setattr("tracking.bundle.load_bundle", lambda directory: _FakeBundle())
    stages = {**MODEL_FREE, "box3d": "fpointnet"}
    with pytest.raises(PipelineError, match=r"fake_bundle: model 'fp' .* built a Linear"):
        build_block("fake_bundle", appearance="reid", **stages)
