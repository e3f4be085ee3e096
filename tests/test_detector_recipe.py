"""The detector recipes compose, run fast_dev_run on a tiny JRDB-format set, and export."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from detector_synthetic import WIDTH, write_synthetic_jrdb

from datamodules.detection import (
    DetectionDataError,
    DetectionDataModule,
    JRDBPanoramas,
    TileDataset,
    evenly_spaced,
)
from models.detection import TilingConfig, predict_panorama, tiling_from_normalisation
from tracking.io.jrdb.splits import read_splits

CONF = Path(__file__).resolve().parents[1] / "conf"
TILING = ["model.tiling.tile_width=288", "model.tiling.overlap=96"]


@pytest.fixture(scope="module")
def synthetic_root(tmp_path_factory) -> Path:
    return write_synthetic_jrdb(tmp_path_factory.mktemp("det") / "sample_jrdb")


def _compose(overrides: list[str]):
    from hydra import compose, initialize_config_dir
    from hydra.core.hydra_config import HydraConfig

    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("train.yaml", overrides=overrides, return_hydra_config=True)
    HydraConfig.instance().set_config(cfg)
    return cfg


def test_jrdb_panoramas_read_labels_and_tiles(synthetic_root) -> None:
    source = JRDBPanoramas(synthetic_root, read_splits(synthetic_root)["train"])
    assert len(source) == 6
    frame = source.frame(0)
    assert frame.image.shape == (144, WIDTH, 3) and frame.image.dtype == np.uint8
    assert frame.boxes[0, 2] > WIDTH  # the seam person keeps x2 > width
    tiles = TileDataset(source, TilingConfig(tile_width=288, overlap=96), label_id=0, augment=False)
    assert len(tiles) == 6 * 3  # 3 tiles per panorama
    found = 0
    for k in range(3):
        image, target = tiles[k * len(source)]  # tile k of frame 0
        assert tuple(image.shape) == (3, 144, 288)
        assert (target["boxes"][:, 2] <= 288).all() and (target["labels"] == 0).all()
        found += len(target["boxes"])
    assert found >= 3  # every person whole in at least one tile


def test_max_frames_spreads_over_every_sequence(synthetic_root) -> None:
    """A capped source (the recipes' val) takes frames across all sequences, not the first
    sequence's first frames: on the benchmark those were one sparse room."""
    assert evenly_spaced(list(range(10)), 4) == [0, 3, 6, 9]
    assert evenly_spaced(list(range(10)), 1) == [0]
    assert evenly_spaced(list(range(3)), 5) == [0, 1, 2]
    whole = JRDBPanoramas(synthetic_root, read_splits(synthetic_root)["train"])
    capped = JRDBPanoramas(synthetic_root, read_splits(synthetic_root)["train"], max_frames=3)
    assert capped.index == [whole.index[0], whole.index[2], whole.index[5]]
    assert len({name for name, _ in capped.index}) == len({name for name, _ in whole.index})


def test_augmented_tiles_are_seeded(synthetic_root) -> None:
    source = JRDBPanoramas(synthetic_root, read_splits(synthetic_root)["train"])
    cfg = TilingConfig(tile_width=288, overlap=96)
    a = TileDataset(source, cfg, 0, augment=True, seed=5)[2]
    b = TileDataset(source, cfg, 0, augment=True, seed=5)[2]
    torch.testing.assert_close(a[0], b[0])
    torch.testing.assert_close(a[1]["boxes"], b[1]["boxes"])


def test_bad_inputs_name_file_and_frame(synthetic_root, tmp_path) -> None:
    missing_root = tmp_path / "no_splits"
    missing_root.mkdir()
    with pytest.raises(FileNotFoundError, match="splits.json: missing"):
        DetectionDataModule(root=str(missing_root)).setup("fit")
    name = read_splits(synthetic_root)["val"][0]
    bad_root = tmp_path / "bad"
    import shutil

    shutil.copytree(synthetic_root, bad_root)
    (bad_root / "images" / "image_stitched" / name / "000001.jpg").write_bytes(b"not a jpeg")
    labels_path = bad_root / "labels" / "labels_2d_stitched" / f"{name}.json"
    labels = json.loads(labels_path.read_text())
    labels["labels"]["000002.jpg"][1]["box"][2] = 0.0  # zero width: the reader allows it
    labels_path.write_text(json.dumps(labels))
    source = JRDBPanoramas(bad_root, [name])
    with pytest.raises(
        DetectionDataError, match=rf"000001.jpg \(sequence {name}, frame 1\): image"
    ):
        source.frame(1)
    with pytest.raises(DetectionDataError, match=r"frame 2\) labels_2d_stitched: box 1 is empty"):
        source.frame(2)
    dm = DetectionDataModule(root=str(tmp_path / "nowhere"))
    with pytest.raises(DetectionDataError, match="dataset root not found"):
        dm.setup("fit")


@pytest.mark.parametrize(
    "recipe",
    [
        ["experiment=sample_detector", "model.net.weights=null"],
        pytest.param(
            [
                "experiment=sample_detector_frcnn",
                "model.net.min_size=144",
                "model.net.max_size=288",
            ],
            marks=pytest.mark.slow,  # ~20 s: two MobileNetV3 FPN builds on CPU
        ),
    ],
)
def test_recipe_fast_dev_run_and_export_round_trip(recipe, synthetic_root, tmp_path) -> None:
    from jrmot_train.train import train
    from models.bundle import load_bundle, write_bundle

    cfg = _compose(
        [
            *recipe,
            "debug=fast_dev_run",
            "trainer.detect_anomaly=false",
            f"paths.data_dir={synthetic_root.parent}",
            f"paths.log_dir={tmp_path}/logs",
            f"paths.output_dir={tmp_path}/out",
            *TILING,
        ]
    )
    metrics, objects = train(cfg)
    assert torch.isfinite(metrics["train/loss"])
    assert "val/AP50" in metrics and metrics["val/num_gt"] == 3  # one val panorama, 3 people
    module = objects["model"]
    artifact = module.export_artifact()
    assert artifact.kind == "detector" and artifact.class_names == ("person",)
    assert artifact.config.get("weights") is None
    assert artifact.normalisation["tiling"]["tile_width"] == 288
    write_bundle(tmp_path / "bundle", [artifact], source_checkpoint=None)
    rebuilt = load_bundle(tmp_path / "bundle").model("detector")
    frame = objects["datamodule"].val_source.frame(0)
    tiling = tiling_from_normalisation(
        load_bundle(tmp_path / "bundle").entry("detector").normalisation
    )
    module.net.eval()
    for net in (module.net, rebuilt):  # barely trained: keep every candidate for the comparison
        if hasattr(net, "score_thresh"):
            net.score_thresh = 0.0
        else:
            net.model.roi_heads.score_thresh = 0.0
    a = predict_panorama(module.net, frame.image, tiling)
    b = predict_panorama(rebuilt, frame.image, tiling)
    assert len(a.boxes) > 0
    np.testing.assert_allclose(a.boxes, b.boxes, atol=1e-4)
    np.testing.assert_allclose(a.scores, b.scores, atol=1e-6)


@pytest.fixture(scope="module")
def generated_root(tmp_path_factory) -> Path:
    from datamodules.sample import generate
    from datamodules.sample.config import SampleSetConfig

    root = tmp_path_factory.mktemp("gen") / "sample_jrdb"
    generate.generate_sample_set(root, SampleSetConfig(sequences=3, frames=4, seed=1))
    return root


def test_default_recipe_fast_dev_run_on_the_generated_sample_set(generated_root, tmp_path) -> None:
    from jrmot_train.train import train

    cfg = _compose(
        [
            "experiment=sample_detector",
            "model.net.weights=null",
            "debug=fast_dev_run",
            "trainer.detect_anomaly=false",
            f"paths.data_dir={generated_root.parent}",
            f"paths.log_dir={tmp_path}/logs",
            f"paths.output_dir={tmp_path}/out",
        ]
    )
    metrics, objects = train(cfg)
    assert torch.isfinite(metrics["train/loss"]) and metrics["val/num_gt"] > 0
    tiles = objects["datamodule"].train_set
    assert tiles.pano_width == 1128 and tiles.tile_width == 288 and len(tiles.starts) == 6
