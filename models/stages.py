"""The detection block's stages built from an exported bundle (``models.bundle``), on CPU or GPU.

Each adapter turns one bundle model into a stage of ``tracking.pipeline.stages``: numpy in, numpy
out, every detection of the frame in one batch. Models are found by kind (detector, reid,
fpointnet, fusion); the entry's ``normalisation`` says how to prepare inputs.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np
import torch
from numpy.typing import NDArray

from tracking.geometry.projection import CylindricalCamera
from tracking.geometry.transforms import FloatArray
from tracking.pipeline.crops import IMAGENET_MEAN, IMAGENET_STD, PIXEL_RANGE, normalise_crops
from tracking.pipeline.detection_block import APPEARANCES, Appearance, DetectionBlock, PipelineError
from tracking.pipeline.reference import FrustumCentroidEstimator
from tracking.pipeline.stages import AppearanceEncoder, BoxEstimator3D, Detector2D, FeatureFusion

if TYPE_CHECKING:
    from models.bundle import Bundle
    from models.detection.tiling import TilingConfig
    from models.fpointnet.model import FPointNet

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


def _loaded(bundle: Bundle | None) -> Bundle:
    # build_block loads the bundle whenever a stage reads one; this only narrows the Optional
    if bundle is None:
        raise PipelineError("build_block: a bundle stage was chosen but no bundle was loaded")
    return bundle


def _entry_by_kind(bundle: Bundle, kind: str) -> str:
    names = [n for n in bundle.names if bundle.entry(n).kind == kind]
    if not names:
        from models.bundle import BundleError

        kinds = {n: bundle.entry(n).kind for n in bundle.names}
        raise BundleError(f"{bundle.directory}: no model of kind {kind!r}; it holds {kinds}")
    # the plain name first ("reid" before "reid_vehicle")
    return sorted(names, key=lambda n: (n != kind, n))[0]


@dataclass
class BundleDetector:
    """The bundle's 2D detector on the whole panorama (wrap-around tiles, seam-aware NMS)."""

    model: torch.nn.Module
    tiling: TilingConfig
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
        # normalised by the function training's Dataset uses (tracking.pipeline.crops)
        x = normalise_crops(crops, self.mean, self.std, self.pixel_range)
        out = self.model(torch.from_numpy(x).to(self.device))
        g = out.global_features if hasattr(out, "global_features") else out
        return g.float().cpu().numpy()


@dataclass
class BundleFPointNet:
    """F-PointNet v1 on each 2D box's frustum, through ``models.fpointnet.fpointnet_on_boxes``
    (the same code as the fusion feature cache and training's frustums): one batch per frame,
    boxes rotated back to the base frame, the penultimate layer as the 3D feature.

    The model lives on ``device``; the helper sends each frame's frustum batch to the model's
    device and returns numpy on the CPU.
    """

    model: FPointNet
    device: torch.device
    num_points: int = 1024
    min_points: int = 5
    intensity_scale: float = DEFAULT_INTENSITY_SCALE
    class_index: int = 0
    seed: int = 0
    rng: np.random.Generator = field(init=False)

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(self.seed)

    def __call__(
        self, points: FloatArray, boxes2d: FloatArray, camera: CylindricalCamera
    ) -> tuple[FloatArray, NDArray[np.float32], NDArray[np.bool_]]:
        from models.fpointnet.inference import fpointnet_on_boxes

        c = self.model.in_channels
        pts = np.asarray(points, dtype=np.float64)
        if pts.shape[1] < c:
            pts = np.column_stack([pts, np.zeros((len(pts), c - pts.shape[1]))])
        pts = pts[:, :c].copy()
        if c > 3:
            pts[:, 3] *= self.intensity_scale
        classes = np.full(len(boxes2d), self.class_index)
        res = fpointnet_on_boxes(
            self.model, camera, pts, boxes2d, classes, self.num_points, self.rng, self.min_points
        )
        _sync(self.device)
        boxes = np.where(res.valid[:, None], res.boxes3d, np.nan)
        return boxes, res.features, res.valid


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
    bundle_dir: str | Path | None,
    *,
    device: torch.device | str = "cpu",
    detector: str = "bundle",
    reid: str = "bundle",
    box3d: str = "fpointnet",
    fusion: str = "bundle",
    appearance: str = "fused",
    score_threshold: float | None = None,
) -> DetectionBlock:
    """A ``DetectionBlock`` from the bundle's detector, re-id, F-PointNet and fusion models.

    Each stage can instead be model-free (ablations, or a first run before any training):
    detector "labels" (``LabelDetector``; the caller sets its labels per sequence), reid
    "histogram", box3d "centroid", fusion "concat". ``bundle_dir`` may be None when no stage
    reads it.
    """
    from tracking.pipeline.reference import ColourHistogramEncoder, LabelDetector

    _check_choices(detector, reid, box3d, fusion, appearance)
    device = torch.device(device) if isinstance(device, str) else device
    uses_bundle = "bundle" in (detector, reid, fusion) or box3d == "fpointnet"
    bundle = _load_bundle(bundle_dir) if uses_bundle else None
    threshold = DEFAULT_SCORE_THRESHOLD if score_threshold is None else float(score_threshold)

    det: Detector2D = (
        _bundle_detector(_loaded(bundle), device, threshold)
        if detector == "bundle"
        else LabelDetector({})
    )
    encoder: AppearanceEncoder = (
        _bundle_reid(_loaded(bundle), device) if reid == "bundle" else ColourHistogramEncoder()
    )
    estimator: BoxEstimator3D = (
        _bundle_fpointnet(_loaded(bundle), device)
        if box3d == "fpointnet"
        else FrustumCentroidEstimator()
    )
    fuse = _fusion_stage(bundle, device, fusion, box3d) if appearance == "fused" else None
    return DetectionBlock(
        det,
        encoder,
        estimator,
        fuse,
        score_threshold=threshold,
        appearance=cast(Appearance, appearance),  # checked against APPEARANCES by _check_choices
    )


def _check_choices(detector: str, reid: str, box3d: str, fusion: str, appearance: str) -> None:
    choices = {
        "detector": (detector, ("bundle", "labels")),
        "reid": (reid, ("bundle", "histogram")),
        "box3d": (box3d, ("fpointnet", "centroid")),
        "fusion": (fusion, ("bundle", "concat")),
        "appearance": (appearance, APPEARANCES),
    }
    for key, (value, allowed) in choices.items():
        if value not in allowed:
            raise PipelineError(f"{key}: {value!r} is not one of {allowed}")


def _load_bundle(bundle_dir: str | Path | None) -> Bundle:
    if bundle_dir is None:
        raise PipelineError("a bundle is needed (--bundle) unless every stage is model-free")
    from models.bundle import load_bundle

    return load_bundle(bundle_dir)


def _bundle_detector(bundle: Bundle, device: torch.device, threshold: float) -> BundleDetector:
    """The bundle's detector with the tiling it was trained with (its entry's normalisation)."""
    from models.detection.tiling import TilingConfig

    det_name = _entry_by_kind(bundle, "detector")
    tiling = TilingConfig(**dict(bundle.entry(det_name).normalisation.get("tiling", {})))
    return BundleDetector(bundle.model(det_name, device), tiling, device, min_score=threshold)


def _bundle_reid(bundle: Bundle, device: torch.device) -> BundleReid:
    """The bundle's re-id model with its input size and pixel normalisation (ImageNet's when the
    entry names none)."""
    reid_name = _entry_by_kind(bundle, "reid")
    norm = bundle.entry(reid_name).normalisation
    return BundleReid(
        bundle.model(reid_name, device),
        tuple(norm.get("input_hw", (256, 128))),
        np.asarray(norm.get("mean", IMAGENET_MEAN), np.float32),
        np.asarray(norm.get("std", IMAGENET_STD), np.float32),
        device,
        float(norm.get("pixel_range", PIXEL_RANGE)),
    )


def _bundle_fpointnet(bundle: Bundle, device: torch.device) -> BundleFPointNet:
    """The bundle's F-PointNet on ``device`` with its frustum normalisation; the person class is
    the one it scores (the first class when it has none called pedestrian)."""
    from models.fpointnet.model import FPointNet

    fp_name = _entry_by_kind(bundle, "fpointnet")
    fp_entry = bundle.entry(fp_name)
    model = bundle.model(fp_name, device)
    if not isinstance(model, FPointNet):
        raise PipelineError(
            f"{bundle.directory}: model {fp_name!r} of kind 'fpointnet' built a "
            f"{type(model).__name__}, not an FPointNet"
        )
    classes = [c.lower() for c in (fp_entry.class_names or model.class_names)]
    fnorm = fp_entry.normalisation
    return BundleFPointNet(
        model,
        device,
        num_points=int(fnorm.get("num_points", 1024)),
        min_points=int(fnorm.get("min_points", 5)),
        intensity_scale=float(fnorm.get("intensity_scale", DEFAULT_INTENSITY_SCALE)),
        class_index=classes.index(PERSON) if PERSON in classes else 0,
    )


def _fusion_stage(
    bundle: Bundle | None, device: torch.device, fusion: str, box3d: str
) -> FeatureFusion:
    """The fused appearance's fusion: the bundle's MLP (which needs F-PointNet features) or the
    plain concatenation."""
    from tracking.pipeline.reference import ConcatFusion

    if fusion == "bundle" and box3d != "fpointnet":
        raise PipelineError(
            "the bundle's fusion MLP takes F-PointNet features: with box3d='centroid' use "
            "appearance 'reid' or fusion 'concat'"
        )
    if fusion == "bundle":
        bundle = _loaded(bundle)
        return BundleFusion(bundle.model(_entry_by_kind(bundle, "fusion"), device), device)
    return ConcatFusion()
