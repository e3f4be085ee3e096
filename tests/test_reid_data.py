"""Re-id crops: sources, panorama crops across the seam, the P x K sampler, the datamodule."""

from __future__ import annotations

import json
import sys
import types
from collections import Counter
from dataclasses import dataclass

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
    folder_identity,
)


def test_folder_identity_rules():
    assert folder_identity("0051_c3s1_005551_00.jpg") == "market/0051"
    assert folder_identity("0001_c7_f0106449.jpg") == "duke/0001"
    assert folder_identity("0318_001_01_0303noon_0111_4_ex.jpg") == "other/0318"
    for unlabelled in [
        "b0387_c2s1_090996_00.jpg",
        "l0155_c3s1.jpg",
        "back0100_c3s2.jpg",
        "045_388_gan0734_c3s2_064678_06.jpg",
        "bbb.jpg",
        "c1s1_001051.jpg",
    ]:
        assert folder_identity(unlabelled) is None, unlabelled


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


@dataclass
class _Labels:
    ids: list[str]
    boxes: np.ndarray


class _FakeSequence:
    """Three frames, a 40-px-wide panorama; pedestrian:1 straddles the seam."""

    frame_ids = [0, 1, 2]

    def __init__(self, name: str) -> None:
        self.name = name

    def load_image(self, frame: int, camera: str = "stitched") -> np.ndarray:
        assert camera == "stitched"
        image = np.zeros((30, 40, 3), np.uint8)
        image[:, :, 0] = frame * 50
        return image

    def labels_2d_stitched(self, frame: int) -> _Labels:
        return _Labels(
            ids=["pedestrian:1", "pedestrian:2", "car:1", "pedestrian:3"],
            boxes=np.array(
                [
                    [35.0, 0.0, 45.0, 28.0],
                    [5.0, 2.0, 15.0, 30.0],
                    [0.0, 0.0, 20.0, 28.0],
                    [0.0, 0.0, 5.0, 4.0],
                ]  # too short: skipped
            ),
        )


class _FakeDataset:
    def __init__(self, root) -> None:
        self.root = root

    def sequence(self, name: str) -> _FakeSequence:
        return _FakeSequence(name)


@pytest.fixture
def fake_jrdb(tmp_path, monkeypatch):
    module = types.ModuleType("datamodules.jrdb")
    module.JRDBDataset = _FakeDataset
    monkeypatch.setitem(sys.modules, "datamodules.jrdb", module)
    (tmp_path / "splits.json").write_text(
        json.dumps({"train": ["seq_a"], "val": ["seq_b"], "test": []})
    )
    return tmp_path


def test_jrdb_source_identities_per_sequence(fake_jrdb):
    source = JRDBCropSource(root=str(fake_jrdb), min_height=10, group_frames=2)
    train, val = source.load((16, 8))
    assert sorted(set(train.identities)) == ["seq_a/pedestrian:1", "seq_a/pedestrian:2"]
    assert sorted(set(val.identities)) == ["seq_b/pedestrian:1", "seq_b/pedestrian:2"]
    assert len(train) == 6 and train.images.shape == (6, 16, 8, 3)
    assert sorted(set(train.groups)) == ["seq_a/0", "seq_a/1"]  # frames 0,1 -> 0; 2 -> 1
    cars, _ = JRDBCropSource(root=str(fake_jrdb), categories=["car"], min_height=10).load((16, 8))
    assert set(cars.identities) == {"seq_a/car:1"}
    capped, _ = JRDBCropSource(root=str(fake_jrdb), min_height=10, max_per_identity=2).load((16, 8))
    assert Counter(capped.identities.tolist()) == {"seq_a/pedestrian:1": 2, "seq_a/pedestrian:2": 2}


def test_jrdb_source_without_splits_file(tmp_path):
    with pytest.raises(CropDataError, match="splits.json"):
        JRDBCropSource(root=str(tmp_path)).load((16, 8))


def test_folder_source_errors(tmp_path):
    with pytest.raises(CropDataError, match="not found"):
        FolderCropSource(str(tmp_path / "absent")).load((16, 8))
    (tmp_path / "0001_c1.jpg").write_bytes(b"not a jpeg")
    with pytest.raises(CropDataError, match="0001_c1.jpg: not a readable image"):
        FolderCropSource(str(tmp_path)).load((16, 8))


def test_folder_source_on_written_images(tmp_path):
    for person in range(4):
        for view in range(2):
            cv2.imwrite(
                str(tmp_path / f"{person:04d}_c{view}s1_00.jpg"),
                np.full((40, 20, 3), 40 * person, np.uint8),
            )
    cv2.imwrite(str(tmp_path / "b0001_c1.jpg"), np.zeros((40, 20, 3), np.uint8))
    train, val = FolderCropSource(str(tmp_path), val_fraction=0.5, seed=0).load((16, 8))
    assert len(train) + len(val) == 8
    assert len(set(train.identities)) == 2 and len(set(val.identities)) == 2


@pytest.mark.data
def test_real_crops_data_path(shared_data):
    source = FolderCropSource(str(shared_data / "reid_crops"), val_fraction=0.3, seed=0)
    module = ReIDDataModule(source, input_hw=(128, 64), p=4, k=2)
    module.setup()
    names = set(module.train_set.identity_names) | set(module.val_set.identity_names)
    assert len(names) > 40
    # Market person 0001's two query crops (two cameras) are one identity, Duke's 0001 another
    everything = np.concatenate(
        [module.train_set.crops.identities, module.val_set.crops.identities]
    )
    assert (everything == "market/0001").sum() == 2 and (everything == "duke/0001").sum() == 1
    assert not any("gan" in n or n.startswith(("b", "l")) for n in names)
    batch = next(iter(module.train_dataloader()))
    assert batch["image"].shape == (8, 3, 128, 64)
    assert len(set(batch["label"].tolist())) == 4
