"""F-PointNet's training data: one item per labelled object, the LiDAR frustum of its 2D box.

Frames come from the adapters of ``datamodules.frustum_frames`` (JRDB-format layout, KITTI
object frames; their names are importable from here too). ``FrustumDataset`` keeps, per object,
only the points inside a widened 2D box, so that training-time 2D box jitter can re-cut the
frustum without holding whole clouds. Frustum geometry (mask, centre view, sampling) is
``tracking.geometry.frustum``: the very code the inference-time detection block runs.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from itertools import islice
from pathlib import Path

import lightning as L
import numpy as np
import torch
from numpy.typing import NDArray
from torch.utils.data import DataLoader, Dataset, get_worker_info

from datamodules.frustum_frames import (
    FrustumDataError,
    FrustumFrame,
    detection_frames,
    frame_from_detections,
    iter_jrdb_frustum_frames,
    iter_kitti_object_frustum_frames,
    jrdb_frustum_frames,
    kitti_object_frustum_frames,
)
from tracking.geometry.boxes import points_in_boxes3d
from tracking.geometry.frustum import (
    Camera,
    extract_frustum,
    frustum_mask,
    project_cloud,
    rotate_boxes_z,
)
from tracking.io.jrdb.splits import read_split

__all__ = [
    "FrustumDataError",
    "FrustumDataModule",
    "FrustumDataset",
    "FrustumFrame",
    "JitterConfig",
    "detection_frames",
    "frame_from_detections",
    "iter_jrdb_frustum_frames",
    "iter_kitti_object_frustum_frames",
    "jrdb_frustum_frames",
    "kitti_object_frustum_frames",
    "kitti_split_indices",
    "read_split",
]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class JitterConfig:
    """Training-time 2D box jitter, F-PointNet style: centre shift and scale, as fractions of the
    box size (uniform in +-shift, 1 +- scale)."""

    shift: float = 0.1
    scale: float = 0.1


@dataclass
class _Pool:
    name: str
    points: NDArray  # (Q, C) float32, inside the widened box
    camera: Camera
    box2d: NDArray
    box3d: NDArray
    class_id: int


class FrustumDataset(Dataset):
    """One item per object with at least ``min_points`` frustum points.

    Items (dict of tensors): points (num_points, C) float32 frustum frame; one_hot (K,);
    seg (num_points,) int64; box (7,) float32 frustum frame; size_class () int64;
    angle () float64 (frustum frame -> caller frame is a +z rotation by it); index () int64.
    ``skipped`` counts objects left out and why.
    """

    def __init__(
        self,
        frames: Iterable[FrustumFrame],
        num_classes: int,
        num_points: int = 1024,
        in_channels: int = 4,
        min_points: int = 5,
        jitter: JitterConfig | None = None,
        seed: int = 0,
    ) -> None:
        self.num_classes = num_classes
        self.num_points = num_points
        self.in_channels = in_channels
        self.min_points = min_points
        self.jitter = jitter
        self.seed = seed
        self.skipped: dict[str, int] = {"too_few_frustum_points": 0, "no_points_in_box": 0}
        self._pools: list[_Pool] = []
        widen = 0.0 if jitter is None else jitter.shift + jitter.scale
        for frame in frames:
            self._add_frame(frame, widen)
        if sum(self.skipped.values()):
            log.info("FrustumDataset: skipped objects %s", self.skipped)
        self._rng = np.random.default_rng(seed)
        self._rng_worker: int | None = None

    def _add_frame(self, frame: FrustumFrame, widen: float) -> None:
        if frame.points.shape[1] < self.in_channels:
            raise FrustumDataError(
                f"{frame.name}: points have {frame.points.shape[1]} channels, "
                f"in_channels={self.in_channels}"
            )
        pts = frame.points[:, : self.in_channels]
        projected = project_cloud(frame.camera, pts) if len(frame.boxes2d) else None
        for k in range(len(frame.boxes2d)):
            cid = int(frame.class_ids[k])
            if not 0 <= cid < self.num_classes:
                raise FrustumDataError(
                    f"{frame.name}: object {k} field 'class_ids' is {cid}, "
                    f"expected 0..{self.num_classes - 1}"
                )
            box = frame.boxes2d[k]
            inside = frustum_mask(frame.camera, pts[:, :3], box, projected)
            if inside.sum() < self.min_points:
                self.skipped["too_few_frustum_points"] += 1
                continue
            if not points_in_boxes3d(pts[inside, :3], frame.boxes3d[k : k + 1]).any():
                self.skipped["no_points_in_box"] += 1
                continue
            pool = (
                frustum_mask(frame.camera, pts[:, :3], _widen(box, widen), projected)
                if widen
                else inside
            )
            self._pools.append(
                _Pool(
                    f"{frame.name}#{k}",
                    pts[pool].astype(np.float32),
                    frame.camera,
                    box.copy(),
                    frame.boxes3d[k].copy(),
                    cid,
                )
            )

    def __len__(self) -> int:
        return len(self._pools)

    def class_ids(self) -> NDArray[np.int64]:
        return np.array([p.class_id for p in self._pools], dtype=np.int64)

    def mean_sizes(self, class_names: Sequence[str]) -> list[list[float]]:
        """(K, 3) mean [l, w, h] of each class's boxes among the kept objects; raises naming a
        class with none."""
        out = []
        for k, name in enumerate(class_names):
            sizes = [p.box3d[3:6] for p in self._pools if p.class_id == k]
            if not sizes:
                raise FrustumDataError(f"no training box of class '{name}' for its size cluster")
            out.append([float(v) for v in np.mean(sizes, axis=0)])
        return out

    def _item_rng(self, index: int) -> np.random.Generator:
        if self.jitter is None:
            # evaluation items are the same every epoch
            return np.random.default_rng([self.seed, index])
        info = get_worker_info()
        if info is not None and self._rng_worker != info.seed:
            # each worker (and each epoch's fresh workers) draws its own stream
            self._rng = np.random.default_rng([self.seed, info.seed % (2**32)])
            self._rng_worker = info.seed
        return self._rng

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        pool = self._pools[index]
        rng = self._item_rng(index)
        box = pool.box2d if self.jitter is None else _jitter(pool.box2d, self.jitter, rng)
        pts = pool.points.astype(np.float64)
        fr = extract_frustum(pool.camera, pts, box, self.num_points, rng, min_points=1)
        if fr is None or fr.num_in_box < self.min_points:
            # a jittered box that lost the object falls back to the labelled box
            fr = extract_frustum(pool.camera, pts, pool.box2d, self.num_points, rng)
        if fr is None:  # pools are built from boxes with points (_add_frame): a broken invariant
            raise FrustumDataError(f"item {index}: no LiDAR point in its labelled box's frustum")
        box3d = rotate_boxes_z(pool.box3d[None], -fr.angle)
        seg = points_in_boxes3d(fr.points[:, :3], box3d)[0]
        one_hot = np.zeros(self.num_classes, dtype=np.float32)
        one_hot[pool.class_id] = 1.0
        return {
            "points": torch.from_numpy(fr.points.astype(np.float32)),
            "one_hot": torch.from_numpy(one_hot),
            "seg": torch.from_numpy(seg.astype(np.int64)),
            "box": torch.from_numpy(box3d[0].astype(np.float32)),
            "size_class": torch.tensor(pool.class_id, dtype=torch.int64),
            "angle": torch.tensor(fr.angle, dtype=torch.float64),
            "index": torch.tensor(index, dtype=torch.int64),
        }


def _widen(box: NDArray, frac: float) -> NDArray:
    x1, y1, x2, y2 = box
    dx, dy = (x2 - x1) * frac, (y2 - y1) * frac
    return np.array([x1 - dx, y1 - dy, x2 + dx, y2 + dy])


def _jitter(box: NDArray, cfg: JitterConfig, rng: np.random.Generator) -> NDArray:
    x1, y1, x2, y2 = box
    w, h = x2 - x1, y2 - y1
    cx = (x1 + x2) / 2 + rng.uniform(-cfg.shift, cfg.shift) * w
    cy = (y1 + y2) / 2 + rng.uniform(-cfg.shift, cfg.shift) * h
    w *= 1 + rng.uniform(-cfg.scale, cfg.scale)
    h *= 1 + rng.uniform(-cfg.scale, cfg.scale)
    return np.array([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2])




class FrustumDataModule(L.LightningDataModule):
    """Frustum items for the F-PointNet recipe.

    source: "jrdb" (JRDB-format layout: generated sample set or JRDB; splits from splits.json)
    or "kitti_object" (KITTI object frames; ``train_split`` / ``val_split`` name a file of frame
    indices, relative to ``root`` or absolute, or are comma-separated indices). size_clusters: null = the mean [l, w, h] of each class's training boxes.
    jitter_shift / jitter_scale: training-time 2D box jitter (fractions of the box size).
    max_frames: cap on frames per split (tiny test configs).
    train_detections: null, or a folder of ``<sequence>.json`` 2D detections in JRDB's stitched
    label schema (``tracking.io.jrdb.write_labels_2d``): training frustums then come from the
    detections matched to labels (2D IoU >= ``detection_min_iou``) instead of the labels' boxes.
    """

    def __init__(
        self,
        root: str,
        source: str = "jrdb",
        class_names: Sequence[str] = ("pedestrian",),
        train_split: str = "train",
        val_split: str = "val",
        size_clusters: Sequence[Sequence[float]] | None = None,
        num_points: int = 1024,
        in_channels: int = 4,
        min_points: int = 5,
        jitter_shift: float = 0.1,
        jitter_scale: float = 0.1,
        frame_stride: int = 1,
        max_frames: int | None = None,
        intensity_scale: float = 1.0 / 255.0,
        train_detections: str | None = None,
        detection_min_iou: float = 0.5,
        batch_size: int = 32,
        val_batch_size: int = 64,
        num_workers: int = 0,
        seed: int = 0,
    ) -> None:
        super().__init__()
        if source not in ("jrdb", "kitti_object"):
            raise ValueError(
                f"FrustumDataModule: source must be jrdb or kitti_object, got {source}"
            )
        self.root, self.source = str(root), source
        self.class_names = list(class_names)
        self.splits = {"train": train_split, "val": val_split}
        self.size_clusters = None if size_clusters is None else [list(s) for s in size_clusters]
        self.num_points, self.in_channels, self.min_points = num_points, in_channels, min_points
        self.jitter = JitterConfig(jitter_shift, jitter_scale)
        self.frame_stride, self.max_frames = frame_stride, max_frames
        if train_detections is not None and source != "jrdb":
            raise ValueError("FrustumDataModule: train_detections needs source=jrdb")
        self.train_detections, self.detection_min_iou = train_detections, detection_min_iou
        self.intensity_scale = intensity_scale
        self.batch_size, self.val_batch_size = batch_size, val_batch_size
        self.num_workers, self.seed = num_workers, seed
        self.datasets: dict[str, FrustumDataset] = {}

    def frames(self, split: str) -> Iterator[FrustumFrame]:
        """The split's frames, read one at a time (the datasets keep only frustum points)."""
        name = self.splits[split]
        if self.source == "kitti_object":
            frames = iter_kitti_object_frustum_frames(
                self.root, self.class_names, kitti_split_indices(self.root, str(name))
            )
        else:
            frames = iter_jrdb_frustum_frames(
                self.root, read_split(self.root, name), self.class_names, self.frame_stride,
                self.intensity_scale,
            )  # fmt: skip
        if split == "train" and self.train_detections is not None:
            frames = detection_frames(frames, Path(self.train_detections), self.detection_min_iou)
        return frames if self.max_frames is None else islice(frames, self.max_frames)

    def _prepare(self) -> None:
        if self.datasets:
            return
        self.datasets["train"] = FrustumDataset(
            self.frames("train"), len(self.class_names), self.num_points, self.in_channels,
            self.min_points, self.jitter, self.seed,
        )  # fmt: skip
        self.datasets["val"] = FrustumDataset(
            self.frames("val"), len(self.class_names), self.num_points, self.in_channels,
            self.min_points, None, self.seed,
        )  # fmt: skip
        if self.size_clusters is None:
            self.size_clusters = self.datasets["train"].mean_sizes(self.class_names)

    def setup(self, stage: str | None = None) -> None:
        self._prepare()

    def model_config_overrides(self) -> dict:
        self._prepare()
        return {
            "net": {
                "class_names": self.class_names,
                "size_clusters": self.size_clusters,
                "in_channels": self.in_channels,
            },
            "num_points": self.num_points,
            "normalisation": {
                "channels": ["x", "y", "z", "intensity"][: self.in_channels],
                "intensity_scale": self.intensity_scale,
                "min_points": self.min_points,
                "frame": "frustum frame (tracking.geometry.frustum.extract_frustum)",
            },
        }

    def train_dataloader(self) -> DataLoader:
        return DataLoader(
            self.datasets["train"],
            batch_size=self.batch_size,
            shuffle=True,
            drop_last=len(self.datasets["train"]) > self.batch_size,
            num_workers=self.num_workers,
            generator=torch.Generator().manual_seed(self.seed),
        )

    def val_dataloader(self) -> DataLoader:
        return DataLoader(
            self.datasets["val"], batch_size=self.val_batch_size, num_workers=self.num_workers
        )


def kitti_split_indices(root: str | Path, split: str) -> list[int]:
    """Frame indices from a split file (one index per line, e.g. KITTI's val.txt) or "0,5,7"."""
    for path in (Path(split), Path(root) / split):
        if path.is_file():
            rows = [r.strip() for r in path.read_text().splitlines() if r.strip()]
            try:
                return [int(r) for r in rows]
            except ValueError as err:
                raise FrustumDataError(
                    f"{path}: expected one frame index per line ({err})"
                ) from err
    try:
        return [int(i) for i in split.split(",") if i.strip()]
    except ValueError as err:
        raise FrustumDataError(
            f"KITTI split '{split}': neither a file under {root} nor comma-separated indices"
        ) from err
