"""Re-id crops: sources, panorama crops across the seam, the P x K sampler, the datamodule."""

from __future__ import annotations

import json
from collections import Counter

import cv2
import numpy as np
import pytest

from datamodules.reid import (
    CropDataError,
    CropKey,
    FolderCropSource,
    JRDBCropSource,
    PKBatchSampler,
    ReIDCropDataset,
    ReIDDataModule,
    SyntheticCropSource,
    cut_panorama_crop,
)
from tracking.io.jrdb import JRDBBoxes2D, write_labels_2d


def test_panorama_crop_wraps_across_seam():
    image = np.zeros((4, 10, 3), np.uint8)
    image[:, :, 0] = np.arange(10)
    crop = cut_panorama_crop(image, np.array([8.0, 1.0, 12.0, 3.0]))
    assert crop.shape == (2, 4, 3)
    assert crop[0, :, 0].tolist() == [8, 9, 0, 1]
    with pytest.raises(CropDataError, match="empty crop"):
        cut_panorama_crop(image, np.array([5.0, 3.0, 5.0, 4.0]))


def test_pk_sampler_structure_determinism_and_ranks():
    labels = np.repeat(np.arange(6), [1, 2, 3, 4, 5, 6])
    sampler = PKBatchSampler(labels, p=3, k=4, num_batches=5, seed=7)
    batches = list(sampler)
    assert len(batches) == len(sampler) == 5
    for batch in batches:
        assert len(batch) == 12
        counts = Counter(int(labels[key.index]) for key in batch)
        assert len(counts) == 3 and set(counts.values()) == {4}
    assert list(sampler) == batches  # same epoch, same batches
    sampler.set_epoch(1)
    assert list(sampler) != batches
    ranks = [list(PKBatchSampler(labels, 3, 4, 5, seed=7, rank=r, world_size=2)) for r in (0, 1)]
    assert all(len(r) == 5 for r in ranks)
    assert ranks[0] != ranks[1]
    with pytest.raises(CropDataError, match=">= 2 identities"):
        PKBatchSampler(np.zeros(4, int), 2, 2, 1, seed=0)


def test_dataset_items_and_augmentation_keys():
    train, val = SyntheticCropSource(num_identities=6, views_per_identity=3, seed=1).load((32, 16))
    assert set(train.identities).isdisjoint(set(val.identities))
    dataset = ReIDCropDataset(train, mean=(0.5, 0.5, 0.5), std=(0.25, 0.25, 0.25))
    item = dataset[0]
    assert item["image"].shape == (3, 32, 16)
    flipped = dataset[CropKey(0, flip=True)]["image"]
    np.testing.assert_allclose(flipped.numpy(), item["image"].numpy()[:, :, ::-1])
    expected = (train.images[0, 5, 3, 1] / 255.0 - 0.5) / 0.25
    assert item["image"][1, 5, 3].item() == pytest.approx(expected, abs=1e-6)


def _write_jrdb_layout(root, sequences=("seq_a", "seq_b")) -> None:
    """Three frames per sequence on a 40-px-wide panorama; pedestrian:1 straddles the seam,
    pedestrian:3 is too short to keep."""
    boxes = np.array(
        [
            [35.0, 0.0, 45.0, 28.0],
            [5.0, 2.0, 15.0, 30.0],
            [0.0, 0.0, 20.0, 28.0],
            [0.0, 0.0, 5.0, 4.0],
        ]
    )
    names = np.array(["pedestrian:1", "pedestrian:2", "car:1", "pedestrian:3"])
    for name in sequences:
        frames = {}
        for frame in range(3):
            image = np.zeros((30, 40, 3), np.uint8)
            image[:, 36:, 2] = 200  # red (RGB) right of x=36: pedestrian:1's left part
            path = root / "images" / "image_stitched" / name / f"{frame:06d}.jpg"
            path.parent.mkdir(parents=True, exist_ok=True)
            cv2.imwrite(str(path), image)
            frames[frame] = JRDBBoxes2D(
                names, np.array([1, 2, 1, 3]), boxes, np.full(4, -1), np.zeros(4, bool)
            )
        write_labels_2d(root / "labels" / "labels_2d_stitched" / f"{name}.json", frames)
    (root / "splits.json").write_text(
        json.dumps({"train": ["seq_a"], "val": ["seq_b"], "test": []})
    )


def test_jrdb_source_identities_per_sequence(tmp_path):
    _write_jrdb_layout(tmp_path)
    source = JRDBCropSource(root=str(tmp_path), min_height=10, group_frames=2)
    train, val = source.load((16, 8))
    assert sorted(set(train.identities)) == ["seq_a/pedestrian:1", "seq_a/pedestrian:2"]
    assert sorted(set(val.identities)) == ["seq_b/pedestrian:1", "seq_b/pedestrian:2"]
    assert len(train) == 6 and train.images.shape == (6, 16, 8, 3)
    assert sorted(set(train.groups)) == ["seq_a/0", "seq_a/1"]  # frames 0,1 -> 0; 2 -> 1
    seam = train.images[train.identities == "seq_a/pedestrian:1"][0]
    assert (
        seam[:, 1:3, 0].mean() > 150 and seam[:, -3:, 0].mean() < 50
    )  # red part left, wrapped part dark
    cars, _ = JRDBCropSource(root=str(tmp_path), categories=["car"], min_height=10).load((16, 8))
    assert set(cars.identities) == {"seq_a/car:1"}
    capped, _ = JRDBCropSource(root=str(tmp_path), min_height=10, max_per_identity=2).load((16, 8))
    assert Counter(capped.identities.tolist()) == {"seq_a/pedestrian:1": 2, "seq_a/pedestrian:2": 2}


def test_jrdb_source_without_val_sequences_holds_out_identities(tmp_path):
    _write_jrdb_layout(tmp_path, sequences=("seq_a",))
    (tmp_path / "splits.json").write_text(json.dumps({"train": ["seq_a"], "val": []}))
    train, val = JRDBCropSource(root=str(tmp_path), min_height=10, val_fraction=0.5).load((16, 8))
    assert len(set(train.identities)) == 1 and len(set(val.identities)) == 1
    assert set(train.identities).isdisjoint(val.identities)


def test_jrdb_source_without_splits_file(tmp_path):
    from tracking.io.errors import DataFormatError

    with pytest.raises(FileNotFoundError, match="splits.json: missing"):
        JRDBCropSource(root=str(tmp_path)).load((16, 8))
    (tmp_path / "splits.json").write_text('{"train": ')
    with pytest.raises(DataFormatError, match="splits.json:line 1: not JSON"):
        JRDBCropSource(root=str(tmp_path)).load((16, 8))


def test_folder_source_errors(tmp_path):
    with pytest.raises(CropDataError, match="not found"):
        FolderCropSource(str(tmp_path / "absent")).load((16, 8))
    with pytest.raises(CropDataError, match="no labelled crops"):
        FolderCropSource(str(tmp_path)).load((16, 8))
    (tmp_path / "0001_c1s1_000001_00.jpg").write_bytes(b"not a jpeg")
    with pytest.raises(CropDataError, match="0001_c1s1_000001_00.jpg.*not a decodable"):
        FolderCropSource(str(tmp_path)).load((16, 8))


def test_folder_source_on_written_images(tmp_path):
    for person in range(4):
        for view in range(2):
            name = f"{person + 1:04d}_c{view + 1}s1_000001_00.jpg"
            cv2.imwrite(str(tmp_path / name), np.full((40, 20, 3), 40 * person, np.uint8))
    cv2.imwrite(str(tmp_path / "b0001_c1s1_000001_00.jpg"), np.zeros((40, 20, 3), np.uint8))
    train, val = FolderCropSource(str(tmp_path), val_fraction=0.5, seed=0).load((16, 8))
    assert len(train) + len(val) == 8
    assert len(set(train.identities)) == 2 and len(set(val.identities)) == 2
    assert "market:0001/camera2" in set(train.groups) | set(val.groups)


@pytest.mark.data
def test_real_crops_data_path(shared_data):
    source = FolderCropSource(str(shared_data / "reid_crops"), val_fraction=0.3, seed=0)
    module = ReIDDataModule(source, input_hw=(128, 64), p=4, k=2)
    module.setup()
    names = set(module.train_set.identity_names) | set(module.val_set.identity_names)
    # Market person 0001's two query crops (two cameras) are one identity, Duke's 0001 another
    everything = np.concatenate(
        [module.train_set.crops.identities, module.val_set.crops.identities]
    )
    assert (everything == "market:0001").sum() == 2 and (everything == "duke:0001").sum() == 1
    assert len(everything) == 87 and len(names) == 83  # as docs/data.md counts them
    batch = next(iter(module.train_dataloader()))
    assert batch["image"].shape == (8, 3, 128, 64)
    assert len(set(batch["label"].tolist())) == 4
