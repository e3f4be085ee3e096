"""Running a detector on numpy images: the helpers the inference-time pipeline calls."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from torch import Tensor, nn

from models.detection.tiling import TilingConfig, cut_tile, merge_tile_detections, tile_layout

PERSON_LABEL_KEY = "person_label"


@dataclass
class Detections2DArrays:
    """Person detections of one image: ``boxes (N, 4) float64 [x1, y1, x2, y2]`` pixels of that
    image (on a panorama x1 in [0, W), x2 > W across the seam), ``scores (N,) float64``."""

    boxes: NDArray[np.float64]
    scores: NDArray[np.float64]


def tiling_from_normalisation(normalisation: Mapping[str, Any]) -> TilingConfig:
    """The tiling an exported detector was validated with (its bundle ``normalisation``)."""
    if "tiling" not in normalisation:
        raise KeyError("detector normalisation has no 'tiling' entry (exported before tiling?)")
    return TilingConfig(**dict(normalisation["tiling"]))


def image_to_tensor(image: NDArray, where: str = "image") -> Tensor:
    """(H, W, 3) uint8 RGB -> (3, H, W) float32 in [0, 1]."""
    arr = np.asarray(image)
    if arr.ndim != 3 or arr.shape[2] != 3 or arr.dtype != np.uint8:
        raise ValueError(f"{where}: expected (H, W, 3) uint8 RGB, got {arr.shape} {arr.dtype}")
    return torch.from_numpy(np.ascontiguousarray(arr)).permute(2, 0, 1).float() / 255.0


@torch.no_grad()
def _run(model: nn.Module, tensors: list[Tensor], batch_size: int) -> list[dict[str, Tensor]]:
    device = next(model.parameters()).device
    was_training = model.training
    model.eval()
    out: list[dict[str, Tensor]] = []
    for i in range(0, len(tensors), batch_size):
        out += model([t.to(device) for t in tensors[i : i + batch_size]])
    model.train(was_training)
    return out


def _persons(model: nn.Module, result: dict[str, Tensor], min_score: float) -> Detections2DArrays:
    label = getattr(model, PERSON_LABEL_KEY, None)
    keep = result["scores"] >= min_score
    if label is not None:
        keep &= result["labels"] == label
    return Detections2DArrays(
        result["boxes"][keep].double().cpu().numpy(), result["scores"][keep].double().cpu().numpy()
    )


def predict(
    model: nn.Module, images: list[NDArray], min_score: float = 0.0, batch_size: int = 8
) -> list[Detections2DArrays]:
    """Person boxes of each (H, W, 3) uint8 RGB image (plain images, no wrap-around)."""
    tensors = [image_to_tensor(im, f"image {i}") for i, im in enumerate(images)]
    return [_persons(model, r, min_score) for r in _run(model, tensors, batch_size)]


def predict_panorama(
    model: nn.Module,
    image: NDArray,
    tiling: TilingConfig,
    min_score: float = 0.0,
    batch_size: int = 8,
) -> Detections2DArrays:
    """Person boxes on a 360-degree (H, W, 3) uint8 panorama: wrap-around tiles, detections
    merged by seam-aware NMS; boxes in panorama pixels with x1 in [0, W)."""
    width = image.shape[1]
    starts, tile_w = tile_layout(width, tiling)
    tiles = [image_to_tensor(cut_tile(image, int(s), tile_w), f"tile {s}") for s in starts]
    dets = [_persons(model, r, min_score) for r in _run(model, tiles, batch_size)]
    boxes, scores = merge_tile_detections(
        [d.boxes for d in dets], [d.scores for d in dets], starts, tile_w, width, tiling
    )
    return Detections2DArrays(boxes, scores)
