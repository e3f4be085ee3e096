"""The detection block's stages built from an exported bundle (``tracking.bundle``), on CPU or GPU.

Each adapter turns one bundle model into a stage of ``tracking.pipeline.stages``: numpy in, numpy
out, every detection of the frame in one batch. Models are found by kind (detector, reid,
fpointnet, fusion); the entry's ``normalisation`` says how to prepare inputs.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from numpy.typing import NDArray

from tracking.geometry.projection import CylindricalCamera
from tracking.geometry.transforms import FloatArray
from tracking.pipeline.detection_block import DetectionBlock, PipelineError
from tracking.pipeline.reference import FrustumCentroidEstimator

log = logging.getLogger(__name__)

PERSON = "pedestrian"
# JRDB's Velodyne intensity is 0..255; the frustum training data feeds it in [0, 1]
DEFAULT_INTENSITY_SCALE = 1.0 / 255.0
DEFAULT_SCORE_THRESHOLD = 0.3  # 2D detections kept for the later stages


def resolve_device(name: str = "auto") -> torch.device:
    """ "auto": the GPU when torch sees one, else the CPU; otherwise the named device."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    dev = torch.device(name)
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise PipelineError(f"--device {name}: torch sees no GPU here (use auto or cpu)")
    return dev


def _sync(device: torch.device) -> None:
    # stage timings must include the GPU work, not just its launch
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def _entry_by_kind(bundle, kind: str):
    names = [n for n in bundle.names if bundle.entry(n).kind == kind]
    if not names:
        from tracking.bundle import BundleError

        kinds = {n: bundle.entry(n).kind for n in bundle.names}
        raise BundleError(f"{bundle.directory}: no model of kind {kind!r}; it holds {kinds}")
    # the plain name first ("reid" before "reid_vehicle")
    return sorted(names, key=lambda n: (n != kind, n))[0]


@dataclass
class BundleDetector:
    """The bundle's 2D detector on the whole panorama (wrap-around tiles, seam-aware NMS)."""

    model: torch.nn.Module
    tiling: object
    device: torch.device
    min_score: float = DEFAULT_SCORE_THRESHOLD

    def __call__(self, image: NDArray[np.uint8]) -> tuple[FloatArray, FloatArray]:
        from models.detection.predict import predict_panorama

        d = predict_panorama(self.model, image, self.tiling, min_score=self.min_score)
        _sync(self.device)
        return d.boxes, d.scores


@dataclass
class BundleReid:
    """Aligned-ReID global features of (N, h, w, 3) uint8 RGB crops, normalised as in training.

    The global feature (before any normalisation) is what the fusion MLP was trained on
    (``datamodules.fusion_features.ReIDCropEncoder``), so the tracker sees the same thing.
    """

    model: torch.nn.Module
    input_hw: tuple[int, int]
    mean: NDArray[np.float32]
    std: NDArray[np.float32]
    device: torch.device
    pixel_range: float = 255.0

    @torch.no_grad()
    def __call__(self, crops: NDArray[np.uint8]) -> NDArray[np.float32]:
        x = (
            torch.from_numpy(np.ascontiguousarray(crops))
            .to(self.device)
            .permute(0, 3, 1, 2)
            .float()
        )
        mean = torch.as_tensor(self.mean, device=self.device)[:, None, None]
        std = torch.as_tensor(self.std, device=self.device)[:, None, None]
        out = self.model((x / self.pixel_range - mean) / std)
        g = out.global_features if hasattr(out, "global_features") else out
        return g.float().cpu().numpy()


@dataclass
class BundleFPointNet:
    """F-PointNet v1 on each 2D box's frustum (all frustums of a frame in one batch).

    Frustums come from ``tracking.geometry.frustum.extract_frustum`` (the training data's code):
    rotated to the centre view, sampled to ``num_points`` with a seeded rng. The predicted box is
    rotated back to the base frame; the penultimate layer is the 3D feature.
    """

    model: torch.nn.Module
    device: torch.device
    num_points: int = 1024
    min_points: int = 5
    intensity_scale: float = DEFAULT_INTENSITY_SCALE
    class_index: int = 0
    seed: int = 0
    rng: np.random.Generator = field(init=False)

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(self.seed)

    @torch.no_grad()
    def __call__(self, points: FloatArray, boxes2d: FloatArray, camera: CylindricalCamera):
        from tracking.geometry.frustum import extract_frustum, rotate_boxes_z

        n = len(boxes2d)
        c = self.model.in_channels
        pts = np.asarray(points, dtype=np.float64)
        if pts.shape[1] < c:
            pts = np.column_stack([pts, np.zeros((len(pts), c - pts.shape[1]))])
        pts = pts[:, :c].copy()
        if c > 3:
            pts[:, 3] *= self.intensity_scale
        frustums = [
            extract_frustum(camera, pts, b, self.num_points, self.rng, self.min_points)
            for b in boxes2d
        ]
        valid = np.array([f is not None for f in frustums], bool)
        boxes = np.full((n, 7), np.nan)
        feats = np.zeros((n, self.model.feature_dim), np.float32)
        if not valid.any():
            return boxes, feats, valid
        batch = np.stack([f.points for f in frustums if f is not None]).astype(np.float32)
        one_hot = torch.zeros(len(batch), self.model.num_classes, device=self.device)
        one_hot[:, self.class_index] = 1.0
        out = self.model(torch.from_numpy(batch).to(self.device), one_hot)
        local = decode_fpointnet_boxes(self.model, out)  # (B, 7) frustum frame
        angles = [f.angle for f in frustums if f is not None]
        boxes[valid] = np.concatenate(
            [rotate_boxes_z(b[None], a) for b, a in zip(local, angles, strict=True)]
        )
        feats[valid] = out.feature.float().cpu().numpy()
        return boxes, feats, valid


def decode_fpointnet_boxes(model, out) -> FloatArray:
    """F-PointNet heads -> (B, 7) [x, y, z, l, w, h, yaw] in the frustum frame (the argmax bins)."""
    import models.fpointnet as fp

    if hasattr(fp, "decode_boxes"):
        return np.asarray(fp.decode_boxes(model, out), dtype=np.float64)
    from models.fpointnet.box_coder import decode_heading

    hb = out.heading_scores.argmax(dim=1)
    yaw = decode_heading(
        hb, out.heading_residuals.gather(1, hb[:, None])[:, 0], model.num_heading_bins
    )
    sc = out.size_scores.argmax(dim=1)
    size = model.size_clusters[sc] + out.size_residuals[torch.arange(len(sc)), sc]
    return torch.cat([out.center, size, yaw[:, None]], dim=1).double().cpu().numpy()


@dataclass
class BundleFusion:
    """The fusion MLP on (f2d, f3d)."""

    model: torch.nn.Module
    device: torch.device

    @torch.no_grad()
    def __call__(self, f2d: NDArray[np.float32], f3d: NDArray[np.float32]) -> NDArray[np.float32]:
        a = torch.from_numpy(np.ascontiguousarray(f2d, np.float32)).to(self.device)
        b = torch.from_numpy(np.ascontiguousarray(f3d, np.float32)).to(self.device)
        return self.model(a, b).float().cpu().numpy()


def build_block(
    bundle_dir: str | Path,
    *,
    device: torch.device | str = "cpu",
    box3d: str = "fpointnet",
    appearance: str = "fused",
    score_threshold: float | None = None,
) -> DetectionBlock:
    """A ``DetectionBlock`` from the bundle's detector, re-id, F-PointNet and fusion models."""
    from models.detection.tiling import TilingConfig
    from tracking.bundle import load_bundle

    device = torch.device(device) if isinstance(device, str) else device
    bundle = load_bundle(bundle_dir)
    det_name = _entry_by_kind(bundle, "detector")
    det_entry = bundle.entry(det_name)
    tiling = TilingConfig(**dict(det_entry.normalisation.get("tiling", {})))
    threshold = DEFAULT_SCORE_THRESHOLD if score_threshold is None else float(score_threshold)
    detector = BundleDetector(bundle.model(det_name, device), tiling, device, min_score=threshold)

    reid_name = _entry_by_kind(bundle, "reid")
    norm = bundle.entry(reid_name).normalisation
    reid = BundleReid(
        bundle.model(reid_name, device),
        tuple(norm.get("input_hw", (256, 128))),
        np.asarray(norm.get("mean", (0.485, 0.456, 0.406)), np.float32),
        np.asarray(norm.get("std", (0.229, 0.224, 0.225)), np.float32),
        device,
    )
    if box3d == "fpointnet":
        fp_name = _entry_by_kind(bundle, "fpointnet")
        fp_entry = bundle.entry(fp_name)
        model = bundle.model(fp_name, device)
        classes = [c.lower() for c in (fp_entry.class_names or model.class_names)]
        fnorm = fp_entry.normalisation
        estimator = BundleFPointNet(
            model,
            device,
            num_points=int(fnorm.get("num_points", 1024)),
            min_points=int(fnorm.get("min_points", 5)),
            intensity_scale=float(fnorm.get("intensity_scale", DEFAULT_INTENSITY_SCALE)),
            class_index=classes.index(PERSON) if PERSON in classes else 0,
        )
    elif box3d == "centroid":
        estimator = FrustumCentroidEstimator()
    else:
        raise PipelineError(f"box3d: {box3d!r} is not 'fpointnet' or 'centroid'")
    fusion = None
    if appearance == "fused":
        fusion = BundleFusion(bundle.model(_entry_by_kind(bundle, "fusion"), device), device)
    return DetectionBlock(
        detector, reid, estimator, fusion, score_threshold=threshold, appearance=appearance
    )
