"""Cached [f2D, f3D] features of tracked detections, for training the fusion MLP in seconds.

``cache_fusion_features`` runs a 2D appearance encoder (the trained re-id, or any
``Callable[[list of (H, W, 3) uint8 RGB crops], (N, D2) features]``) and a 3D shape encoder (the
trained F-PointNet through ``FPointNetShapeEncoder``, or any ``Callable[[FrustumFrame],
(N, D3)]``) over labelled frames once and writes one npz. ``FusionFeatureDataset`` reads it and
``IdentityBatchSampler`` builds P identities x K detections batches from different frames, as
FaceNet-style triplet mining needs.
"""

from __future__ import annotations

import logging
import zlib
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from itertools import islice
from pathlib import Path

import lightning as L
import numpy as np
import torch
from numpy.typing import NDArray
from torch.utils.data import DataLoader, Dataset, Sampler

from datamodules.frustum import FrustumFrame, iter_jrdb_frustum_frames
from models.fpointnet.inference import fpointnet_on_boxes
from models.fpointnet.model import FPointNet
from tracking.geometry.projection import CylindricalCamera
from tracking.io.jrdb.splits import read_split
from tracking.pipeline.crops import (
    IMAGENET_MEAN,
    IMAGENET_STD,
    PIXEL_RANGE,
    cut_crop,
    normalise_crops,
    resize_crop,
)

log = logging.getLogger(__name__)

CropEncoder = Callable[[list[NDArray]], NDArray]
ShapeEncoder = Callable[[FrustumFrame], NDArray]
CACHE_FIELDS = ("f2d", "f3d", "identity", "frame", "sequence", "has_3d")


class FeatureCacheError(ValueError):
    """A feature cache file that is missing a field or whose fields disagree in length."""


def colour_histogram_encoder(bins: int = 8) -> CropEncoder:
    """A fixed appearance feature (per-channel histograms, L1-normalised): a stand-in for the
    re-id in tests and a baseline."""

    def encode(crops: list[NDArray]) -> NDArray:
        out = np.zeros((len(crops), 3 * bins), dtype=np.float32)
        for i, crop in enumerate(crops):
            for c in range(3):
                hist, _ = np.histogram(crop[..., c], bins=bins, range=(0, 256))
                out[i, c * bins : (c + 1) * bins] = hist / max(hist.sum(), 1)
        return out

    return encode


class ReIDCropEncoder:
    """Crops -> the re-id model's global feature (``ReIDOutput.global_features``, before any
    normalisation; the fusion MLP normalises its inputs) or the output of any other module. ``normalisation`` as the bundle stores it:
    ``{"mean": [3], "std": [3], "input_hw": [H, W], "pixel_range": 255}`` (RGB)."""

    def __init__(self, model: torch.nn.Module, normalisation: dict, batch_size: int = 64) -> None:
        self.model = model.eval()
        self.mean = tuple(normalisation.get("mean", IMAGENET_MEAN))
        self.std = tuple(normalisation.get("std", IMAGENET_STD))
        self.hw = tuple(normalisation.get("input_hw", [256, 128]))
        self.pixel_range = float(normalisation.get("pixel_range", PIXEL_RANGE))
        self.batch_size = batch_size

    @torch.no_grad()
    def __call__(self, crops: list[NDArray]) -> NDArray:
        """Crops cut by ``tracking.pipeline.crops.cut_crop`` at their own size -> (N, D2)."""
        feats = []
        for s in range(0, len(crops), self.batch_size):
            chunk = np.stack([resize_crop(c, self.hw) for c in crops[s : s + self.batch_size]])
            x = torch.from_numpy(normalise_crops(chunk, self.mean, self.std, self.pixel_range))
            out = self.model(x)
            # the global feature before normalisation, as the tracker's BundleReid passes it
            g = out.global_features if hasattr(out, "global_features") else out
            feats.append(g.float().numpy())
        return np.concatenate(feats) if feats else np.zeros((0, 0), dtype=np.float32)


class FPointNetShapeEncoder:
    """A frame's boxes -> F-PointNet's penultimate-layer shape features (N, F).

    Frustums with fewer than ``min_points`` points get a zero feature (``has_3d`` False in the
    cache). Sampling is seeded per frame so features are repeatable.
    """

    def __init__(
        self, model: FPointNet, num_points: int = 1024, min_points: int = 5, seed: int = 0
    ) -> None:
        self.model = model.eval()
        self.num_points = num_points
        self.min_points = min_points
        self.seed = seed
        self.last_has_3d: NDArray[np.bool_] = np.zeros(0, dtype=bool)

    def __call__(self, frame: FrustumFrame) -> NDArray:
        rng = np.random.default_rng([self.seed, zlib.crc32(frame.name.encode())])
        res = fpointnet_on_boxes(
            self.model, frame.camera, frame.points, frame.boxes2d, frame.class_ids,
            self.num_points, rng, self.min_points,
        )  # fmt: skip
        self.last_has_3d = res.valid
        return res.features


@dataclass
class FeatureCache:
    """N cached detections. f2d: (N, D2) float32; f3d: (N, D3) float32; identity: (N,) str;
    frame: (N,) str frame name; sequence: (N,) str; has_3d: (N,) bool (False: frustum empty)."""

    f2d: NDArray
    f3d: NDArray
    identity: NDArray
    frame: NDArray
    sequence: NDArray
    has_3d: NDArray

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp.npz")
        np.savez(tmp, **{k: getattr(self, k) for k in CACHE_FIELDS})
        tmp.replace(path)
        return path

    @staticmethod
    def load(path: str | Path) -> FeatureCache:
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"fusion feature cache not found: {path}")
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in CACHE_FIELDS if k not in z]
            if missing:
                raise FeatureCacheError(f"{path}: missing field(s) {missing}")
            cache = FeatureCache(**{k: z[k] for k in CACHE_FIELDS})
        n = len(cache.f2d)
        for k in CACHE_FIELDS:
            if len(getattr(cache, k)) != n:
                raise FeatureCacheError(
                    f"{path}: field '{k}' has {len(getattr(cache, k))} rows, f2d {n}"
                )
        for k in ("f2d", "f3d"):
            arr = getattr(cache, k)
            if not np.isfinite(arr).all():
                raise FeatureCacheError(
                    f"{path}: field '{k}' row {int(np.argwhere(~np.isfinite(arr))[0, 0])} is not finite"
                )
        return cache


def cache_fusion_features(
    frames: Iterable[FrustumFrame], crop_encoder: CropEncoder, shape_encoder: ShapeEncoder
) -> FeatureCache:
    """Encode every labelled box with an identity; frames must carry their image."""
    f2d, f3d, ident, frame_names, seqs, has3 = [], [], [], [], [], []
    skipped = 0
    for frame in frames:
        if frame.image is None:
            raise FeatureCacheError(f"{frame.name}: field 'image' is missing (needed for crops)")
        keep = np.array([bool(i) for i in frame.identities], dtype=bool)
        skipped += int((~keep).sum())
        if not keep.any():
            continue
        panorama = isinstance(frame.camera, CylindricalCamera)
        crops = [cut_crop(frame.image, frame.boxes2d[k], panorama) for k in np.flatnonzero(keep)]
        f2d.append(np.asarray(crop_encoder(crops), dtype=np.float32))
        shape = np.asarray(shape_encoder(frame), dtype=np.float32)
        f3d.append(shape[keep])
        ok = getattr(shape_encoder, "last_has_3d", None)
        has3.append(np.ones(keep.sum(), bool) if ok is None or len(ok) != len(keep) else ok[keep])
        ident.append(frame.identities[keep].astype(str))
        frame_names.append(np.full(keep.sum(), frame.name))
        seqs.append(np.full(keep.sum(), frame.name.rsplit("/", 1)[0]))
    if skipped:
        log.info("cache_fusion_features: %d boxes without an identity skipped", skipped)
    if not f2d:
        raise FeatureCacheError("cache_fusion_features: no box with an identity in any frame")
    return FeatureCache(
        np.concatenate(f2d),
        np.concatenate(f3d),
        np.concatenate(ident),
        np.concatenate(frame_names).astype(str),
        np.concatenate(seqs).astype(str),
        np.concatenate(has3),
    )


class FusionFeatureDataset(Dataset):
    """Items: f2d (D2,) float32, f3d (D3,) float32, label () int64 (identity code, per sequence),
    frame () int64 and sequence () int64 codes (for cross-frame retrieval)."""

    def __init__(self, cache: FeatureCache) -> None:
        self.cache = cache
        keys = np.char.add(np.char.add(cache.sequence.astype(str), "|"), cache.identity.astype(str))
        _, self.labels = np.unique(keys, return_inverse=True)
        self.labels = self.labels.astype(np.int64)
        self.frames = np.unique(cache.frame.astype(str), return_inverse=True)[1].astype(np.int64)
        self.sequences = np.unique(cache.sequence.astype(str), return_inverse=True)[1]
        self._f2d = torch.from_numpy(np.ascontiguousarray(cache.f2d, dtype=np.float32))
        self._f3d = torch.from_numpy(np.ascontiguousarray(cache.f3d, dtype=np.float32))

    def __len__(self) -> int:
        return len(self.labels)

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        return {
            "f2d": self._f2d[index],
            "f3d": self._f3d[index],
            "label": torch.tensor(self.labels[index]),
            "frame": torch.tensor(self.frames[index]),
            "sequence": torch.tensor(int(self.sequences[index])),
        }


class IdentityBatchSampler(Sampler[list[int]]):
    """Batches of ``p`` identities x up to ``k`` detections each, drawn from different frames
    where the identity has them; identities seen fewer than twice are never anchors.

    One epoch visits every eligible identity once (in a fresh order per epoch, seeded).
    """

    def __init__(
        self, labels: NDArray, frames: NDArray, p: int = 16, k: int = 4, seed: int = 0
    ) -> None:
        self.p, self.k, self.seed = p, k, seed
        self.epoch = 0
        labels = np.asarray(labels)
        frames = np.asarray(frames)
        self._groups: list[NDArray] = []
        for lab in np.unique(labels):
            rows = np.flatnonzero(labels == lab)
            if len(rows) >= 2:
                self._groups.append(rows)
        self._frames = frames
        if len(self._groups) < 2:
            raise ValueError(
                f"IdentityBatchSampler: need >= 2 identities seen twice, got {len(self._groups)}"
            )

    def __len__(self) -> int:
        return max(1, len(self._groups) // self.p)

    def __iter__(self) -> Iterator[list[int]]:
        rng = np.random.default_rng([self.seed, self.epoch])
        self.epoch += 1
        order = rng.permutation(len(self._groups))
        p = min(self.p, len(order))
        for b in range(len(self)):
            batch: list[int] = []
            for g in order[b * p : (b + 1) * p]:
                batch.extend(self._pick(self._groups[g], rng))
            yield batch

    def _pick(self, rows: NDArray, rng: np.random.Generator) -> list[int]:
        # one row per distinct frame first, then repeats of frames if k exceeds them
        rows = rng.permutation(rows)
        _, first = np.unique(self._frames[rows], return_index=True)
        distinct = rows[np.sort(first)]
        rest = np.setdiff1d(rows, distinct, assume_unique=True)
        chosen = np.concatenate([distinct, rest])[: self.k]
        return chosen.tolist()


class FusionDataModule(L.LightningDataModule):
    """Cached features for the fusion recipe.

    Caches live in ``cache_dir`` as ``<split>-<key>.npz``, the key naming the encoders (the
    bundle's weight checksums), so retrained models never reuse stale features. Encoders:
    ``crop_encoder`` "reid" (the bundle's ``reid`` model) or "colour_histogram" (no re-id needed);
    the shape encoder is always the bundle's ``fpointnet``. ``root``/splits as the frustum data.
    p x k: identities x detections per training batch.
    """

    def __init__(
        self,
        root: str,
        bundle_dir: str,
        cache_dir: str,
        crop_encoder: str = "reid",
        train_split: str = "train",
        val_split: str = "val",
        class_names: Sequence[str] = ("pedestrian",),
        frame_stride: int = 1,
        max_frames: int | None = None,
        intensity_scale: float = 1.0 / 255.0,
        p: int = 16,
        k: int = 4,
        val_batch_size: int = 256,
        num_workers: int = 0,
        seed: int = 0,
    ) -> None:
        super().__init__()
        if crop_encoder not in ("reid", "colour_histogram"):
            raise ValueError(f"crop_encoder must be reid or colour_histogram, got {crop_encoder}")
        self.root, self.bundle_dir, self.cache_dir = str(root), str(bundle_dir), str(cache_dir)
        self.crop_encoder = crop_encoder
        self.splits = {"train": train_split, "val": val_split}
        self.class_names = list(class_names)
        self.frame_stride, self.max_frames = frame_stride, max_frames
        self.intensity_scale = intensity_scale
        self.p, self.k, self.val_batch_size, self.seed = p, k, val_batch_size, seed
        self.num_workers = num_workers
        self.datasets: dict[str, FusionFeatureDataset] = {}

    def cache_path(self, split: str) -> Path:
        from models.bundle import load_bundle

        entries = load_bundle(self.bundle_dir).entries
        names = ["fpointnet"] + (["reid"] if self.crop_encoder == "reid" else [])
        for n in names:
            if n not in entries:
                raise FeatureCacheError(f"{self.bundle_dir}: the bundle has no '{n}' model")
        key = "-".join(entries[n].sha256[:10] for n in names)
        if self.crop_encoder != "reid":
            key += "-" + self.crop_encoder
        stride = f"s{self.frame_stride}" + (f"m{self.max_frames}" if self.max_frames else "")
        return Path(self.cache_dir) / f"{self.splits[split]}-{stride}-{key}.npz"

    def build_cache(self, split: str) -> FeatureCache:
        from models.bundle import load_bundle

        bundle = load_bundle(self.bundle_dir)
        fpn = bundle.model("fpointnet")
        if not isinstance(fpn, FPointNet):
            raise TypeError(f"{bundle.directory}: model 'fpointnet' is a {type(fpn).__name__}")
        norm = bundle.entries["fpointnet"].normalisation
        shape = FPointNetShapeEncoder(
            fpn, int(norm.get("num_points", 1024)), int(norm.get("min_points", 5)), self.seed
        )
        crops: Callable[[list[NDArray]], NDArray]
        if self.crop_encoder == "reid":
            crops = ReIDCropEncoder(bundle.model("reid"), bundle.entries["reid"].normalisation)
        else:
            crops = colour_histogram_encoder()
        seqs = read_split(self.root, self.splits[split])
        frames = iter_jrdb_frustum_frames(
            self.root, seqs, self.class_names, self.frame_stride, self.intensity_scale, True
        )
        if self.max_frames is not None:
            frames = islice(frames, self.max_frames)
        return cache_fusion_features(frames, crops, shape)

    def _prepare(self) -> None:
        if self.datasets:
            return
        for split in ("train", "val"):
            path = self.cache_path(split)
            if not path.is_file():
                log.info("building fusion feature cache %s", path)
                self.build_cache(split).save(path)
            self.datasets[split] = FusionFeatureDataset(FeatureCache.load(path))

    def setup(self, stage: str | None = None) -> None:
        self._prepare()

    def model_config_overrides(self) -> dict:
        self._prepare()
        c = self.datasets["train"].cache
        return {"net": {"dim_2d": int(c.f2d.shape[1]), "dim_3d": int(c.f3d.shape[1])}}

    def train_dataloader(self) -> DataLoader:
        ds = self.datasets["train"]
        sampler = IdentityBatchSampler(ds.labels, ds.frames, self.p, self.k, self.seed)
        return DataLoader(ds, batch_sampler=sampler, num_workers=self.num_workers)

    def val_dataloader(self) -> DataLoader:
        return DataLoader(
            self.datasets["val"], batch_size=self.val_batch_size, num_workers=self.num_workers
        )
