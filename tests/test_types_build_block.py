"""build_block's argument checks that back its types: appearance names, the F-PointNet model."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from models.bundle import ExportArtifact, write_bundle
from models.registry import build_model
from models.stages import BundleFPointNet, BundleFusion, BundleReid, build_block
from tracking.geometry.projection import CylindricalCamera
from tracking.pipeline.detection_block import PipelineError
from tracking.pipeline.reference import ConcatFusion, FrustumCentroidEstimator, LabelDetector
from tracking.pipeline.stages import StageTimer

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
    monkeypatch.setattr("models.bundle.load_bundle", lambda directory: _FakeBundle())
    stages = {**MODEL_FREE, "box3d": "fpointnet"}
    with pytest.raises(PipelineError, match=r"fake_bundle: model 'fp' .* built a Linear"):
        build_block("fake_bundle", appearance="reid", **stages)


def _tiny_bundle(directory: Path) -> None:
    """reid + fpointnet + fusion, each as small as its builder allows (random weights)."""
    torch.manual_seed(0)
    reid_cfg = {"backbone": "mobilenet_v2", "num_classes": 0, "num_stripes": 4, "local_dim": 8}
    fp_cfg = {
        "class_names": ["pedestrian"],
        "size_clusters": [[0.6, 0.6, 1.7]],
        "num_object_points": 64,
        "feature_dim": 32,
        "width": 0.25,
    }
    reid = build_model("reid", reid_cfg).eval()
    dim_2d = int(reid(torch.zeros(1, 3, 64, 32)).global_features.shape[1])
    fusion_cfg = {"dim_2d": dim_2d, "dim_3d": 32, "hidden": [16, 16], "out_dim": 8}
    models = {
        "reid": ("reid", reid_cfg, reid, {"input_hw": [64, 32]}),
        "fpointnet": ("fpointnet", fp_cfg, build_model("fpointnet", fp_cfg), {}),
        "fusion": ("fusion", fusion_cfg, build_model("fusion", fusion_cfg), {}),
    }
    artifacts = [
        ExportArtifact(
            name=name,
            kind=kind,
            config=cfg,
            state_dict=model.state_dict(),
            normalisation=norm,
            class_names=("pedestrian",),
            metrics={},
        )
        for name, (kind, cfg, model, norm) in models.items()
    ]
    write_bundle(directory, artifacts)


def test_bundle_block_runs_a_frame_through_every_bundle_stage(tmp_path):
    _tiny_bundle(tmp_path / "b")
    block = build_block(tmp_path / "b", detector="labels")
    assert isinstance(block.appearance_encoder, BundleReid)
    assert isinstance(block.box_estimator, BundleFPointNet)
    assert isinstance(block.fusion, BundleFusion)
    # the oracle detector is called with the frame index (FrameDetector2D)
    boxes = np.array([[100.0, 20, 140, 100], [400, 30, 430, 90]])
    block.detector.labels = {3: SimpleNamespace(boxes=boxes)}
    rng = np.random.default_rng(0)
    points = np.column_stack(
        [rng.uniform(-10, 10, (4000, 2)), rng.uniform(-1, 1, 4000), rng.uniform(0, 255, 4000)]
    )
    image = rng.integers(0, 255, (120, 720, 3), dtype=np.uint8)
    camera = CylindricalCamera(width=720, height=120, focal_v=90.0, v0=60.0)
    out = block(image, points, camera, StageTimer(), where="tiny", frame=3)
    np.testing.assert_array_equal(out.boxes2d, boxes)
    assert out.features.shape == (2, 8) and out.features.dtype == np.float32
    empty = block(image, points, camera, StageTimer(), where="tiny", frame=4)
    assert len(empty.boxes2d) == 0
