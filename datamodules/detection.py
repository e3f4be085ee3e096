"""Person detection on the JRDB stitched panorama: frames, training tiles and the datamodule.

A ``PanoramaFrame`` is one (H, W, 3) uint8 RGB 360-degree panorama with its person boxes
``(N, 4) float64 [x1, y1, x2, y2]`` panorama pixels (x1 in [0, W), x2 > W across the seam).
Training shows the detector wrap-around tiles (``models.detection.tiling``), at a random column
offset and mirrored at random (both are valid views of a 360-degree image); validation runs the
detector over whole panoramas the way the tracker will (tiles merged by seam-aware NMS).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import lightning as L
import numpy as np
import torch
from numpy.typing import NDArray
from torch.utils.data import DataLoader, Dataset

from models.detection.predict import image_to_tensor
from models.detection.tiling import TilingConfig, boxes_to_tile, cut_tile, tile_layout
from tracking.io.jrdb.splits import read_split

log = logging.getLogger(__name__)


class DetectionDataError(ValueError):
    """Bad detection data; the message names the file / sequence / frame and the field."""


@dataclass
class PanoramaFrame:
    """One panorama: ``image (H, W, 3) uint8 RGB``, ``boxes (N, 4) float64`` xyxy panorama pixels
    of the people to detect, ``ignore (N,) bool`` people neither to reward nor to punish (heavily
    occluded), ``where`` "sequence/frame" for messages."""

    image: NDArray[np.uint8]
    boxes: NDArray[np.float64]
    ignore: NDArray[np.bool_]
    where: str


class PanoramaSource(Protocol):
    """Indexed panoramas with labels."""

    def __len__(self) -> int: ...

    def frame(self, index: int) -> PanoramaFrame: ...


@dataclass
class InMemoryPanoramas:
    """A ``PanoramaSource`` over frames already in memory (tests, synthetic data)."""

    frames: list[PanoramaFrame]

    def __len__(self) -> int:
        return len(self.frames)

    def frame(self, index: int) -> PanoramaFrame:
        return self.frames[index]


def check_boxes(boxes: NDArray, width: int, where: str) -> NDArray[np.float64]:
    """(N, 4) finite panorama boxes with x1 < x2, y1 < y2; raise naming ``where`` and the row."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    names = ("x1", "y1", "x2", "y2")
    bad = ~np.isfinite(b)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise DetectionDataError(f"{where}: box {row} field '{names[col]}' is {b[row, col]}")
    flat = (b[:, 2] <= b[:, 0]) | (b[:, 3] <= b[:, 1])
    if flat.any():
        row = int(np.flatnonzero(flat)[0])
        raise DetectionDataError(f"{where}: box {row} is empty or inverted: {b[row].tolist()}")
    if len(b) and ((b[:, 0] < -width) | (b[:, 2] > 2 * width)).any():
        row = int(np.flatnonzero((b[:, 0] < -width) | (b[:, 2] > 2 * width))[0])
        raise DetectionDataError(f"{where}: box {row} lies off a {width}-wide panorama")
    return b


def evenly_spaced(items: list, n: int) -> list:
    """``n`` of ``items`` at evenly spaced positions, first and last included (all if fewer)."""
    if n >= len(items):
        return list(items)
    if n == 1:
        return [items[0]]
    step = (len(items) - 1) / (n - 1)
    return [items[round(k * step)] for k in range(n)]


class JRDBPanoramas:
    """Stitched panoramas and 2D person labels of JRDB-format sequences (real or generated).

    frame_stride: use every n-th frame (neighbouring frames at 15 fps are near duplicates).
    ignore_occlusion: labels with a JRDB occlusion level >= this index ("Severely_occluded" = 2)
        become ignore regions; -1 keeps all as ordinary labels.
    min_height: labels shorter than this (pixels) become ignore regions.
    max_frames: cap per source (0 = all), for quick runs: that many frames evenly spaced over
        all sequences' frames (not the first sequence's first frames).
    """

    def __init__(
        self,
        root: str | Path,
        sequences: Sequence[str],
        frame_stride: int = 1,
        ignore_occlusion: int = 3,
        min_height: float = 0.0,
        max_frames: int = 0,
    ) -> None:
        from tracking.io.jrdb import JRDBDataset  # numpy-only reader, imported on use

        self.root = Path(root)
        self.dataset = JRDBDataset(self.root)
        self.ignore_occlusion = ignore_occlusion
        self.min_height = min_height
        self.index: list[tuple[str, int]] = []
        self._labels: dict[str, dict[int, Any]] = {}
        for name in sequences:
            seq = self.dataset.sequence(name)
            self._labels[name] = seq.labels_2d()
            self.index += [(name, f) for f in seq.frame_ids[:: max(1, frame_stride)]]
        if max_frames and max_frames < len(self.index):
            self.index = evenly_spaced(self.index, max_frames)
        if not self.index:
            raise DetectionDataError(f"{self.root}: no frames in sequences {list(sequences)}")

    def __len__(self) -> int:
        return len(self.index)

    def frame(self, index: int) -> PanoramaFrame:
        import cv2

        name, frame_id = self.index[index]
        path = self.dataset.image_path(name, frame_id)
        where = f"{path} (sequence {name}, frame {frame_id})"
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is None:
            raise DetectionDataError(f"{where}: image missing or not decodable")
        image = np.ascontiguousarray(bgr[:, :, ::-1], dtype=np.uint8)  # IMREAD_COLOR: 8-bit
        labels = self._labels[name].get(frame_id)
        if labels is None:
            boxes, occ = np.zeros((0, 4)), np.zeros(0, dtype=np.int64)
        else:
            boxes, occ = labels.boxes, np.asarray(labels.occlusion)
        boxes = check_boxes(boxes, image.shape[1], where + " labels_2d_stitched")
        ignore = (boxes[:, 3] - boxes[:, 1]) < self.min_height
        if self.ignore_occlusion >= 0:
            ignore |= occ >= self.ignore_occlusion
        return PanoramaFrame(image, boxes, ignore, where)


class TileDataset(Dataset):
    """Training tiles: item ``k * frames + i`` is tile k of frame i (a random offset shifts all
    tiles of a frame when ``augment``).

    Returns ``(image (3, h, tile_w) float, {"boxes": (M, 4) float32 tile pixels,
    "labels": (M,) int64 = label_id})``. Ignored people are left out of the targets.
    """

    def __init__(
        self,
        source: PanoramaSource,
        tiling: TilingConfig,
        label_id: int,
        augment: bool,
        seed: int = 0,
    ) -> None:
        self.source = source
        self.tiling = tiling
        self.label_id = label_id
        self.augment = augment
        self.seed = seed
        self.epoch = 0
        first = source.frame(0)
        self.pano_width = first.image.shape[1]
        self.starts, self.tile_width = tile_layout(self.pano_width, tiling)

    def __len__(self) -> int:
        return len(self.source) * len(self.starts)

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __getitem__(self, index: int) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        frame_index, tile = index % len(self.source), index // len(self.source)
        frame = self.source.frame(frame_index)
        if frame.image.shape[1] != self.pano_width:
            raise DetectionDataError(
                f"{frame.where}: panorama width {frame.image.shape[1]}, expected {self.pano_width}"
            )
        start = int(self.starts[tile])
        flip = False
        if self.augment:
            rng = np.random.default_rng([self.seed, self.epoch, index])
            start += int(rng.integers(0, self.pano_width))
            flip = bool(rng.integers(0, 2))
        keep = ~frame.ignore
        image = cut_tile(frame.image, start, self.tile_width)
        boxes, _ = boxes_to_tile(
            frame.boxes[keep], start, self.tile_width, self.pano_width, self.tiling.min_visible
        )
        if flip:
            image = image[:, ::-1]
            boxes = np.stack(
                [
                    self.tile_width - boxes[:, 2],
                    boxes[:, 1],
                    self.tile_width - boxes[:, 0],
                    boxes[:, 3],
                ],
                axis=1,
            )
        boxes = boxes[(boxes[:, 2] - boxes[:, 0] >= 1) & (boxes[:, 3] - boxes[:, 1] >= 1)]
        target = {
            "boxes": torch.as_tensor(boxes, dtype=torch.float32).reshape(-1, 4),
            "labels": torch.full((len(boxes),), self.label_id, dtype=torch.int64),
        }
        return image_to_tensor(np.ascontiguousarray(image), frame.where), target


class PanoramaEvalDataset(Dataset):
    """Whole panoramas for validation: ``PanoramaFrame`` items (numpy, not collated)."""

    def __init__(self, source: PanoramaSource) -> None:
        self.source = source

    def __len__(self) -> int:
        return len(self.source)

    def __getitem__(self, index: int) -> PanoramaFrame:
        return self.source.frame(index)


def collate_detection(batch: list) -> tuple[list, list]:
    """Lists of images and targets (detectors take variable-sized lists)."""
    return [b[0] for b in batch], [b[1] for b in batch]


def collate_frames(batch: list[PanoramaFrame]) -> list[PanoramaFrame]:
    return list(batch)


class DetectionDataModule(L.LightningDataModule):
    """Train tiles / val panoramas from a JRDB-format root with ``splits.json`` (or from given
    ``PanoramaSource`` objects, e.g. in tests)."""

    def __init__(
        self,
        root: str = "data/sample_jrdb",
        batch_size: int = 4,
        num_workers: int = 0,
        label_id: int = 0,
        frame_stride: int = 1,
        max_train_frames: int = 0,
        max_val_frames: int = 0,
        ignore_occlusion: int = 3,
        min_height: float = 0.0,
        seed: int = 0,
        tiling: dict | TilingConfig | None = None,
        train_source: PanoramaSource | None = None,
        val_source: PanoramaSource | None = None,
    ) -> None:
        super().__init__()
        self.root = root
        self.batch_size = batch_size
        self.num_workers = num_workers
        self.label_id = label_id
        self.frame_stride = frame_stride
        self.max_train_frames = max_train_frames
        self.max_val_frames = max_val_frames
        self.ignore_occlusion = ignore_occlusion
        self.min_height = min_height
        self.seed = seed
        self.tiling = tiling if isinstance(tiling, TilingConfig) else TilingConfig(**(tiling or {}))
        self.train_source = train_source
        self.val_source = val_source
        self.train_set: TileDataset | None = None

    def _source(self, split: str, max_frames: int) -> PanoramaSource:
        root = Path(self.root)
        if not root.is_dir():
            raise DetectionDataError(
                f"{root}: dataset root not found (generate the sample set: "
                "python -m datamodules.sample.cli --out data/sample_jrdb)"
            )
        return JRDBPanoramas(
            root,
            read_split(root, split),
            frame_stride=self.frame_stride,
            ignore_occlusion=self.ignore_occlusion,
            min_height=self.min_height,
            max_frames=max_frames,
        )

    def setup(self, stage: str | None = None) -> None:
        if self.train_source is None:
            self.train_source = self._source("train", self.max_train_frames)
        if self.val_source is None:
            self.val_source = self._source("val", self.max_val_frames)
        self.train_set = TileDataset(
            self.train_source, self.tiling, self.label_id, augment=True, seed=self.seed
        )

    def train_dataloader(self) -> DataLoader:
        assert self.train_set is not None, "call setup() first"
        if self.trainer is not None:
            self.train_set.set_epoch(self.trainer.current_epoch)
        return DataLoader(
            self.train_set,
            batch_size=self.batch_size,
            shuffle=True,
            num_workers=self.num_workers,
            collate_fn=collate_detection,
            generator=torch.Generator().manual_seed(self.seed),
        )

    def val_dataloader(self) -> DataLoader:
        assert self.val_source is not None, "call setup() first"
        return DataLoader(
            PanoramaEvalDataset(self.val_source),
            batch_size=1,
            num_workers=self.num_workers,
            collate_fn=collate_frames,
        )
