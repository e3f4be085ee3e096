"""The F-PointNet recipe end to end on a tiny generated sample set: fast_dev_run through Hydra,
export into a bundle, reload through ``load_bundle``, and (data) run on a real KITTI frustum."""

import os
from pathlib import Path

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir

from tests.conftest import PROJECT_ROOT

TINY = dict(sequences=3, frames=5, seed=0, width=564)
SMALL = ["data.batch_size=8", "data.val_batch_size=16", "data.num_points=128"]


def tiny_sample_set(base: Path) -> Path:
    """A 3-sequence, 5-frame generated JRDB-format set, written once per test session
    (env JRMOT_TINY_SAMPLE: use an already generated set instead)."""
    given = os.environ.get("JRMOT_TINY_SAMPLE")
    root = Path(given) if given else base / "sample_jrdb_tiny"
    if not (root / "splits.json").exists():
        from datamodules.sample.config import SampleSetConfig
        from datamodules.sample.generate import generate_sample_set

        generate_sample_set(root, SampleSetConfig(**TINY))
    return root


@pytest.fixture(scope="session")
def tiny_root(tmp_path_factory) -> Path:
    return tiny_sample_set(tmp_path_factory.getbasetemp())


def compose_recipe(experiment: str, out: Path, overrides: list[str]):
    with initialize_config_dir(str(PROJECT_ROOT / "conf"), version_base="1.3"):
        return compose(
            "train.yaml",
            overrides=[
                f"experiment={experiment}",
                "debug=fast_dev_run",
                f"paths.output_dir={out}",
                f"paths.log_dir={out}",
                f"paths.root_dir={out}",
                "print_config=false",
                "trainer.detect_anomaly=false",
                *overrides,
            ],
        )


def test_fpointnet_fast_dev_run_export_and_reload(tiny_root, tmp_path):
    from jrmot_train.train import train
    from models.bundle import load_bundle, write_bundle

    torch.set_num_threads(1)
    cfg = compose_recipe("sample_fpointnet", tmp_path, [f"data.root={tiny_root}", *SMALL])
    metrics, objects = train(cfg)
    assert np.isfinite(float(metrics["train/loss"]))
    for name in (
        "val/ap3d_30",
        "val/ap3d_50",
        "val/apbev_50",
        "val/mean_iou3d",
        "val/seg_accuracy",
    ):
        assert 0.0 <= float(metrics[name]) <= 1.0, name
    module = objects["model"].eval()
    artifact = module.export_artifact()
    assert artifact.kind == "fpointnet" and artifact.class_names == ("pedestrian",)
    assert artifact.normalisation["num_points"] == cfg.data.num_points
    # size clusters came from the training boxes: a person is taller than wide
    l, w, h = artifact.config["size_clusters"][0]
    assert h > l > 0 and h > w > 0
    write_bundle(tmp_path / "bundle", [artifact])
    bundle = load_bundle(tmp_path / "bundle")
    model = bundle.model("fpointnet")
    batch = next(iter(objects["datamodule"].val_dataloader()))
    with torch.no_grad():
        a = module.net(batch["points"], batch["one_hot"])
        b = model(batch["points"], batch["one_hot"])
    torch.testing.assert_close(a.feature, b.feature)
    torch.testing.assert_close(module.net.decode(a)[0], model.decode(b)[0])


@pytest.mark.data
def test_a_model_trained_on_the_sample_set_runs_on_a_real_kitti_frustum(
    tiny_root, tmp_path, shared_data
):
    from datamodules.frustum import kitti_object_frustum_frames
    from jrmot_train.train import train
    from tracking.geometry.frustum import extract_frustum

    cfg = compose_recipe(
        "sample_fpointnet", tmp_path, [f"data.root={tiny_root}", "trainer.fast_dev_run=3", *SMALL]
    )
    _, objects = train(cfg)
    net = objects["model"].net.eval()
    (frame,) = kitti_object_frustum_frames(shared_data / "kitti_object", ["Pedestrian"], [0])
    fr = extract_frustum(frame.camera, frame.points, frame.boxes2d[0], cfg.data.num_points,
                         np.random.default_rng(0))  # fmt: skip
    with torch.no_grad():
        out = net(torch.from_numpy(fr.points[None].astype(np.float32)), torch.ones(1, 1))
        box, score = net.decode(out)
    assert out.feature.shape == (1, net.feature_dim) and torch.isfinite(out.feature).all()
    assert torch.isfinite(box).all() and (box[0, 3:6] > 0).all() and 0 <= score.item() <= 1


@pytest.mark.parametrize(
    "experiment, target, monitor",
    [
        ("sample_fpointnet", "datamodules.frustum.FrustumDataModule", "val/ap3d_50"),
        ("jrdb_fpointnet", "datamodules.frustum.FrustumDataModule", "val/ap3d_50"),
        ("kitti_fpointnet", "datamodules.frustum.FrustumDataModule", "val/ap3d_50"),
        ("sample_fusion", "datamodules.fusion_features.FusionDataModule", "val/mAP"),
        ("jrdb_fusion", "datamodules.fusion_features.FusionDataModule", "val/mAP"),
    ],
)
def test_every_3d_recipe_composes(experiment, target, monitor, tmp_path):
    with initialize_config_dir(str(PROJECT_ROOT / "conf"), version_base="1.3"):
        cfg = compose("train.yaml", overrides=[f"experiment={experiment}",
                                               f"paths.output_dir={tmp_path}", f"paths.root_dir={tmp_path}"])  # fmt: skip
    assert cfg.data._target_ == target
    assert cfg.callbacks.model_checkpoint.monitor == cfg.optimized_metric == monitor


def test_training_frustums_from_detection_files(tiny_root, tmp_path):
    from dataclasses import replace

    from datamodules.frustum import FrustumDataError, FrustumDataModule
    from tracking.io.jrdb import JRDBDataset, write_labels_2d
    from tracking.io.jrdb.splits import read_split

    ds = JRDBDataset(tiny_root)
    for seq in read_split(tiny_root, "train"):
        labels = ds.sequence(seq).labels_2d()
        first = min(labels)
        dets = {
            f: replace(b, boxes=b.boxes + [0.5, 0.5, 0.5, 0.5])
            for f, b in labels.items()
            if f != first
        }
        write_labels_2d(tmp_path / f"{seq}.json", dets)
    kw = dict(root=str(tiny_root), num_points=64, min_points=1)
    plain = list(FrustumDataModule(**kw).frames("train"))
    from_dets = list(FrustumDataModule(**kw, train_detections=str(tmp_path)).frames("train"))
    assert len(from_dets[0].boxes2d) == 0  # the first frame has no detections
    for a, b in zip(plain[1:], from_dets[1:], strict=True):
        assert b.identities.tolist() == a.identities.tolist()
        np.testing.assert_allclose(b.boxes2d, a.boxes2d + [0.5, 0.5, 0.5, 0.5])
        np.testing.assert_array_equal(b.boxes3d, a.boxes3d)
    with pytest.raises(FrustumDataError, match="no detections for sequence"):
        next(FrustumDataModule(**kw, train_detections=str(tmp_path / "none")).frames("train"))
