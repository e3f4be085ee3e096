"""Re-identification crops: sources (JRDB-format labels, a folder of crops, synthetic), the P x K
identity sampler, and the LightningDataModule of the Aligned-ReID recipe.

Identities are per sequence: the identity key of a JRDB crop is ``"<sequence>/<label_id>"``.
Validation uses held-out identities (JRDB: the ``val`` sequences of ``splits.json``; folders and
synthetic sets: a seeded fraction of identities), ranked across frames.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import lightning as L
import numpy as np
import torch
from numpy.typing import NDArray
from torch.utils.data import DataLoader, Dataset, Sampler

from tracking.io.jrdb.splits import read_splits
from tracking.pipeline.crops import (
    IMAGENET_MEAN,
    IMAGENET_STD,
    PIXEL_RANGE,
    cut_crop,
    normalise_crops,
    resize_crop,
)

log = logging.getLogger(__name__)


class CropDataError(ValueError):
    """Re-id crops that cannot be built: unreadable image, bad box, too few identities."""


@dataclass
class CropSet:
    """images: (N, H, W, 3) uint8 RGB crops resized to the network input; identities: (N,) str
    identity keys; groups: (N,) str, items of one group never match each other at evaluation
    (the same frame, or a window of frames)."""

    images: NDArray[np.uint8]
    identities: NDArray[np.str_]
    groups: NDArray[np.str_]

    def __post_init__(self) -> None:
        n = len(self.images)
        if self.images.ndim != 4 or self.images.shape[-1] != 3:
            raise CropDataError(f"crop images must be (N, H, W, 3), got {self.images.shape}")
        if self.identities.shape != (n,) or self.groups.shape != (n,):
            raise CropDataError(
                f"{n} crops with {self.identities.shape} identities, {self.groups.shape} groups"
            )

    def __len__(self) -> int:
        return len(self.images)

    def subset(self, mask: NDArray[np.bool_]) -> CropSet:
        return CropSet(self.images[mask], self.identities[mask], self.groups[mask])

    @staticmethod
    def empty(input_hw: tuple[int, int]) -> CropSet:
        return CropSet(
            np.zeros((0, *input_hw, 3), np.uint8), np.array([], dtype=str), np.array([], dtype=str)
        )


def cut_panorama_crop(image: NDArray[np.uint8], box: NDArray[np.floating]) -> NDArray[np.uint8]:
    """A labelled xyxy box's pixels on the 360-degree panorama (``tracking.pipeline.crops``: the
    deployment path; x2 > width wraps across the seam). A label box without area, or outside
    the image rows, is an error in the labels, not a one-pixel crop."""
    height, width = image.shape[:2]
    x1, y1, x2, y2 = (float(v) for v in box)
    if x2 <= x1 or min(y2, height) <= max(y1, 0):
        raise CropDataError(f"empty crop box {list(box)} in a {width}x{height} image")
    return cut_crop(image, np.asarray(box, dtype=np.float64), wrap=True)


def split_by_identity(crops: CropSet, val_fraction: float, seed: int) -> tuple[CropSet, CropSet]:
    """Hold out a seeded fraction of identities (at least one on each side when possible)."""
    identities = np.unique(crops.identities)
    order = np.random.default_rng(seed).permutation(len(identities))
    n_val = int(round(val_fraction * len(identities)))
    if len(identities) >= 2:
        n_val = min(max(n_val, 1), len(identities) - 1)
    val_ids = set(identities[order[:n_val]].tolist())
    is_val = np.array([i in val_ids for i in crops.identities], dtype=bool)
    return crops.subset(~is_val), crops.subset(is_val)


class CropSource(Protocol):
    """Where crops come from: ``load(input_hw) -> (train, val)`` with disjoint identities."""

    def load(self, input_hw: tuple[int, int]) -> tuple[CropSet, CropSet]: ...


@dataclass
class JRDBCropSource:
    """Crops cut from JRDB-format stitched-panorama 2D labels with track ids.

    root: a JRDB-layout folder with ``splits.json`` (the generated sample set or JRDB itself);
    categories: label-id prefixes to keep (``"pedestrian"``; ``"car"`` for a vehicle model);
    min_height: boxes shorter than this many pixels are skipped (too blurry to identify);
    frame_stride: use every n-th labelled frame (neighbouring frames are near duplicates);
    max_per_identity: cap on crops per identity (evenly spread over its frames), 0 = no cap;
    group_frames: frames in one window of this length do not match each other at evaluation;
    val_fraction, seed: identities held out when ``splits.json`` lists no val sequences.
    """

    root: str
    categories: Sequence[str] = ("pedestrian",)
    min_height: float = 24.0
    frame_stride: int = 1
    max_per_identity: int = 0
    group_frames: int = 1
    val_fraction: float = 0.25
    seed: int = 0

    def load(self, input_hw: tuple[int, int]) -> tuple[CropSet, CropSet]:
        from tracking.io.jrdb import JRDBDataset

        root = Path(self.root)
        splits = read_splits(root)
        dataset = JRDBDataset(root)
        train = self._crops(dataset, splits.get("train", []), input_hw)
        val_sequences = splits.get("val", [])
        if val_sequences:
            return train, self._crops(dataset, val_sequences, input_hw)
        log.info(
            "%s: no val sequences; holding out %.0f%% of identities", root, 100 * self.val_fraction
        )
        return split_by_identity(train, self.val_fraction, self.seed)

    def _wanted_boxes(self, sequence) -> dict[int, list[tuple[str, NDArray]]]:
        """frame -> [(label_id, box)] after the category, height and per-identity filters."""
        labels = sequence.labels_2d()
        per_identity: dict[str, list[tuple[int, NDArray]]] = {}
        skipped = 0
        for frame in sorted(labels)[:: max(self.frame_stride, 1)]:
            boxes = labels[frame]
            for label_id, box in zip(boxes.label_id, boxes.boxes, strict=True):
                if str(label_id).split(":")[0] not in self.categories:
                    continue
                if box[3] - box[1] < self.min_height:
                    skipped += 1
                    continue
                per_identity.setdefault(str(label_id), []).append((frame, box))
        if skipped:
            log.info(
                "%s: %d boxes shorter than %s px skipped", sequence.name, skipped, self.min_height
            )
        by_frame: dict[int, list[tuple[str, NDArray]]] = {}
        for label_id, items in per_identity.items():
            if self.max_per_identity and len(items) > self.max_per_identity:
                keep = np.unique(
                    np.linspace(0, len(items) - 1, self.max_per_identity).round().astype(int)
                )
                items = [items[i] for i in keep]
            for frame, box in items:
                by_frame.setdefault(frame, []).append((label_id, box))
        return by_frame

    def _crops(self, dataset, sequences: Sequence[str], input_hw: tuple[int, int]) -> CropSet:
        from tracking.io.images import read_image_rgb

        images, identities, groups = [], [], []
        for name in sequences:
            sequence = dataset.sequence(name)
            by_frame = self._wanted_boxes(sequence)
            for frame in sorted(by_frame):
                image = read_image_rgb(sequence.image_path(frame))
                for label_id, box in by_frame[frame]:
                    try:
                        crop = cut_panorama_crop(image, box)
                    except CropDataError as err:
                        raise CropDataError(
                            f"sequence {name} frame {frame} label {label_id}: {err}"
                        ) from err
                    images.append(resize_crop(crop, input_hw))
                    identities.append(f"{name}/{label_id}")
                    groups.append(f"{name}/{int(frame) // max(self.group_frames, 1)}")
        if not images:
            return CropSet.empty(input_hw)
        return CropSet(np.stack(images), np.array(identities), np.array(groups))


@dataclass
class FolderCropSource:
    """Crop images under ``root`` named the Market-1501 / DukeMTMC / MSMT17 way (identity and
    camera from the name, see ``datamodules.reid_names``). Group = identity and camera, so a
    query is matched only against other cameras' views of its person (the Market protocol)."""

    root: str
    val_fraction: float = 0.5
    seed: int = 0

    def load(self, input_hw: tuple[int, int]) -> tuple[CropSet, CropSet]:
        from datamodules.reid_names import scan_reid_crops
        from tracking.io.errors import DataFormatError
        from tracking.io.images import read_image_rgb

        try:
            found = scan_reid_crops(self.root)
        except FileNotFoundError as err:
            raise CropDataError(str(err)) from err
        if len(found) == 0:
            raise CropDataError(f"{self.root}: no labelled crops (left out: {found.skipped})")
        images = []
        for path in found.paths:
            try:
                images.append(resize_crop(read_image_rgb(path), input_hw))
            except DataFormatError as err:
                raise CropDataError(str(err)) from err
        identities = np.array([found.identities[i] for i in found.label])
        groups = np.array(
            [f"{identity}/camera{c}" for identity, c in zip(identities, found.camera, strict=True)]
        )
        crops = CropSet(np.stack(images), identities, groups)
        return split_by_identity(crops, self.val_fraction, self.seed)


@dataclass
class SyntheticCropSource:
    """Generated people for tests and smoke runs: each identity has its own upper/lower colours
    and a texture; each view varies in brightness, position and noise. Group = the view index,
    so views of one identity are matched across "frames"."""

    num_identities: int = 16
    views_per_identity: int = 6
    val_fraction: float = 0.25
    seed: int = 0

    def load(self, input_hw: tuple[int, int]) -> tuple[CropSet, CropSet]:
        rng = np.random.default_rng(self.seed)
        h, w = input_hw
        images, identities, groups = [], [], []
        for person in range(self.num_identities):
            upper, lower, accent = rng.integers(30, 226, size=(3, 3))
            split = rng.uniform(0.4, 0.6)
            stripe_period = int(rng.integers(3, 9))
            for view in range(self.views_per_identity):
                canvas = np.full((h, w, 3), rng.integers(60, 200), dtype=np.float64)
                top, bottom = int(h * rng.uniform(0.02, 0.1)), int(h * rng.uniform(0.9, 0.98))
                left, right = int(w * rng.uniform(0.1, 0.25)), int(w * rng.uniform(0.75, 0.9))
                cut = top + int((bottom - top) * split)
                canvas[top:cut, left:right] = upper
                canvas[cut:bottom, left:right] = lower
                canvas[top:cut:stripe_period, left:right] = accent
                canvas *= rng.uniform(0.75, 1.25)
                canvas += rng.normal(0.0, 12.0, size=canvas.shape)
                images.append(np.clip(canvas, 0, 255).astype(np.uint8))
                identities.append(f"synthetic/{person}")
                groups.append(f"view{view}")
        crops = CropSet(np.stack(images), np.array(identities), np.array(groups))
        return split_by_identity(crops, self.val_fraction, self.seed)


@dataclass(frozen=True)
class CropKey:
    """What the sampler asks the dataset for: a crop and its augmentation, decided by the
    sampler's seeded RNG so that a resumed run sees exactly the same batches."""

    index: int
    flip: bool = False
    shift_y: int = 0
    shift_x: int = 0


class ReIDCropDataset(Dataset):
    """Items: ``{"image": (3, H, W) float32 normalised, "label": int64, "group": int64,
    "index": int64}``; labels and groups are contiguous ints over this set."""

    def __init__(self, crops: CropSet, mean: Sequence[float], std: Sequence[float]) -> None:
        self.crops = crops
        self.identity_names, self.labels = np.unique(crops.identities, return_inverse=True)
        _, self.group_ids = np.unique(crops.groups, return_inverse=True)
        self.mean, self.std = tuple(mean), tuple(std)

    def __len__(self) -> int:
        return len(self.crops)

    def __getitem__(self, key: int | CropKey) -> dict[str, torch.Tensor]:
        key = key if isinstance(key, CropKey) else CropKey(int(key))
        image = self.crops.images[key.index]
        if key.flip:
            image = image[:, ::-1]
        if key.shift_y or key.shift_x:
            image = np.roll(image, (key.shift_y, key.shift_x), axis=(0, 1))
        return {
            "image": torch.from_numpy(normalise_crops(image, self.mean, self.std)),
            "label": torch.tensor(self.labels[key.index], dtype=torch.int64),
            "group": torch.tensor(self.group_ids[key.index], dtype=torch.int64),
            "index": torch.tensor(key.index, dtype=torch.int64),
        }


class PKBatchSampler(Sampler[list[CropKey]]):
    """Batches of P identities x K crops each (K drawn with replacement when an identity has
    fewer), as batch-hard triplet mining needs. Deterministic in (seed, epoch); under DDP each
    rank takes its own share of one global sequence of batches (pass rank and world_size, and
    set the trainer's ``use_distributed_sampler: false``)."""

    def __init__(
        self,
        labels: NDArray[np.integer],
        p: int,
        k: int,
        num_batches: int,
        seed: int,
        rank: int = 0,
        world_size: int = 1,
        augment: bool = True,
        max_shift: int = 4,
    ) -> None:
        self.labels = np.asarray(labels)
        self.by_label = [np.flatnonzero(self.labels == c) for c in np.unique(self.labels)]
        if len(self.by_label) < 2:
            raise CropDataError(f"P x K sampling needs >= 2 identities, got {len(self.by_label)}")
        self.p, self.k = min(p, len(self.by_label)), k
        self.num_batches, self.seed = num_batches, seed
        self.rank, self.world_size = rank, world_size
        self.augment, self.max_shift = augment, max_shift
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __len__(self) -> int:
        return self.num_batches

    def __iter__(self) -> Iterator[list[CropKey]]:
        rng = np.random.default_rng([self.seed, self.epoch])
        for batch_number in range(self.num_batches * self.world_size):
            chosen = rng.choice(len(self.by_label), size=self.p, replace=False)
            batch = []
            for c in chosen:
                members = self.by_label[c]
                picks = rng.choice(members, size=self.k, replace=len(members) < self.k)
                for index in picks:
                    flip, dy, dx = False, 0, 0
                    if self.augment:
                        flip = bool(rng.integers(2))
                        dy, dx = (
                            int(v) for v in rng.integers(-self.max_shift, self.max_shift + 1, 2)
                        )
                    batch.append(CropKey(int(index), flip, dy, dx))
            if batch_number % self.world_size == self.rank:
                yield batch


class ReIDDataModule(L.LightningDataModule):
    """source: a ``CropSource`` (Hydra instantiates it from ``data.source``); input_hw: network
    input (height, width); p, k: identities per batch and crops per identity; batches_per_epoch:
    per rank, None = about one pass over the training crops by all ranks together."""

    def __init__(
        self,
        source: CropSource,
        input_hw: Sequence[int] = (256, 128),
        p: int = 8,
        k: int = 4,
        batches_per_epoch: int | None = None,
        val_batch_size: int = 64,
        num_workers: int = 0,
        seed: int = 0,
        augment: bool = True,
        mean: Sequence[float] = IMAGENET_MEAN,
        std: Sequence[float] = IMAGENET_STD,
    ) -> None:
        super().__init__()
        self.source = source
        self.input_hw = (int(input_hw[0]), int(input_hw[1]))
        self.p, self.k = p, k
        self.batches_per_epoch = batches_per_epoch
        self.val_batch_size, self.num_workers = val_batch_size, num_workers
        self.seed, self.augment = seed, augment
        self.mean, self.std = tuple(float(m) for m in mean), tuple(float(s) for s in std)
        self.train_set: ReIDCropDataset | None = None
        self.val_set: ReIDCropDataset | None = None

    def setup(self, stage: str | None = None) -> None:
        if self.train_set is not None:
            return
        train, val = self.source.load(self.input_hw)
        if len(train) == 0:
            raise CropDataError(f"{self.source}: no training crops")
        if len(np.unique(val.identities)) < 2:
            log.warning(
                "%s: fewer than 2 validation identities; rank-1/mAP are not meaningful", self.source
            )
        self.train_set = ReIDCropDataset(train, self.mean, self.std)
        self.val_set = ReIDCropDataset(val, self.mean, self.std)
        log.info(
            "re-id crops: train %d crops / %d ids, val %d crops / %d ids",
            len(train),
            len(self.train_set.identity_names),
            len(val),
            len(self.val_set.identity_names),
        )

    @property
    def num_classes(self) -> int:
        self.setup()
        assert self.train_set is not None
        return len(self.train_set.identity_names)

    def model_config_overrides(self) -> dict:
        """Values the model config takes from the data (merged by ``jrmot_train.train``)."""
        return {"net": {"num_classes": self.num_classes}, "normalisation": self.normalisation}

    @property
    def normalisation(self) -> dict:
        return {
            "mean": list(self.mean),
            "std": list(self.std),
            "input_hw": list(self.input_hw),
            "pixel_range": PIXEL_RANGE,
            "channels": "RGB",
        }

    def train_dataloader(self) -> DataLoader:
        self.setup()
        assert self.train_set is not None
        rank, world = 0, 1
        if self.trainer is not None:
            rank, world = self.trainer.global_rank, self.trainer.world_size
        # batches_per_epoch counts each rank's batches; by default all ranks together make
        # about one pass over the training crops.
        num_batches = self.batches_per_epoch or max(
            1, len(self.train_set) // (self.p * self.k * world)
        )
        sampler = PKBatchSampler(
            self.train_set.labels, self.p, self.k, num_batches, self.seed, rank, world, self.augment
        )
        return DataLoader(
            self.train_set,
            batch_sampler=sampler,
            num_workers=self.num_workers,
            persistent_workers=self.num_workers > 0,
        )

    def val_dataloader(self) -> DataLoader:
        self.setup()
        assert self.val_set is not None
        return DataLoader(
            self.val_set,
            batch_size=self.val_batch_size,
            shuffle=False,
            num_workers=self.num_workers,
        )

    test_dataloader = val_dataloader
