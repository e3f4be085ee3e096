"""Person crops for the re-id model: the one path from an image and a box to the network input,
shared by training (``datamodules.reid``), the fusion feature cache
(``datamodules.fusion_features``) and deployment (``tracking.pipeline.detection_block`` with
``models.stages.BundleReid``), so that the model sees at deployment exactly what it saw in
training.

1. ``cut_crop``: the pixels of one xyxy box. A pixel belongs to the box when its centre does
   (pixel ``i`` covers ``[i, i + 1)``, its centre is ``i + 0.5``): edge ``v`` -> first pixel
   ``ceil(v - 0.5)``, the same rule for all four edges, so integer boxes keep exactly their
   pixels and fractional detector boxes are neither grown nor shrunk on average (floor/ceil
   would grow every box by about one pixel). On the stitched panorama (``wrap=True``) columns
   continue across the 360-degree seam (x2 > width reads from column 0); elsewhere they are
   clipped. Rows are always clipped. A box that keeps no pixel gives the one pixel nearest its
   centre.
2. ``resize_crop``: to the network's (h, w) with ``cv2.INTER_AREA``: people are mostly
   downscaled (a JRDB pedestrian is 100-400 px tall, the input 256), where area averaging does
   not alias as bilinear does; for the rarer upscale OpenCV's INTER_AREA is bilinear.
3. ``normalise_crops``: uint8 HWC RGB -> float32 CHW, ``(x / pixel_range - mean) / std``
   (ImageNet statistics unless the bundle says otherwise), in numpy; torch callers wrap the
   result with ``torch.from_numpy``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np
from numpy.typing import NDArray

from tracking.geometry.transforms import FloatArray

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
PIXEL_RANGE = 255.0
CROP_INTERPOLATION = cv2.INTER_AREA


def _first_pixel(edge: float) -> int:
    """Index of the first pixel whose centre lies at or right of / below ``edge``."""
    return math.ceil(edge - 0.5)


def _span(lo: float, hi: float, size: int, wrap: bool) -> NDArray[np.intp]:
    """Pixel indices along one axis of the box edges ``[lo, hi)``; see the module docstring."""
    start, stop = _first_pixel(lo), _first_pixel(hi)
    if not wrap:
        start, stop = max(start, 0), min(stop, size)
    if stop <= start:
        centre = math.floor(0.5 * (lo + hi))
        start = centre if wrap else min(max(centre, 0), size - 1)
        stop = start + 1
    index = np.arange(start, stop)
    return np.mod(index, size) if wrap else index


def box_pixels(
    box: Sequence[float] | FloatArray, height: int, width: int, wrap: bool
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """(rows, cols) indices of an xyxy pixel box in a ``height`` x ``width`` image (never empty;
    cols wrap around the seam when ``wrap``)."""
    x1, y1, x2, y2 = (float(v) for v in np.asarray(box, dtype=np.float64).reshape(4))
    return _span(y1, y2, height, wrap=False), _span(x1, x2, width, wrap)


def cut_crop(
    image: NDArray[np.uint8], box: Sequence[float] | FloatArray, wrap: bool = True
) -> NDArray[np.uint8]:
    """(h, w, 3) pixels of one xyxy box of ``image`` (a copy), at its own size."""
    rows, cols = box_pixels(box, image.shape[0], image.shape[1], wrap)
    return image[rows[0] : rows[-1] + 1][:, cols]


def resize_crop(crop: NDArray[np.uint8], out_hw: Sequence[int]) -> NDArray[np.uint8]:
    """``crop`` resized to (h, w) = ``out_hw`` with the one interpolation of this module."""
    h, w = int(out_hw[0]), int(out_hw[1])
    return np.asarray(cv2.resize(crop, (w, h), interpolation=CROP_INTERPOLATION), np.uint8)


def crop_panorama(
    image: NDArray[np.uint8], boxes: FloatArray, out_hw: tuple[int, int], wrap: bool = True
) -> NDArray[np.uint8]:
    """(N, 4) xyxy boxes -> (N, h, w, 3) uint8 crops (``cut_crop`` then ``resize_crop``)."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    out = np.zeros((len(b), int(out_hw[0]), int(out_hw[1]), 3), dtype=np.uint8)
    for i, box in enumerate(b):
        out[i] = resize_crop(cut_crop(image, box, wrap), out_hw)
    return out


def normalise_crops(
    crops: NDArray[np.uint8],
    mean: Sequence[float] | NDArray[np.floating] = IMAGENET_MEAN,
    std: Sequence[float] | NDArray[np.floating] = IMAGENET_STD,
    pixel_range: float = PIXEL_RANGE,
) -> NDArray[np.float32]:
    """(..., h, w, 3) uint8 RGB -> (..., 3, h, w) float32 ``(x / pixel_range - mean) / std``."""
    x = np.asarray(crops)
    if x.ndim < 3 or x.shape[-1] != 3:
        raise ValueError(f"normalise_crops: expected (..., h, w, 3) RGB crops, got {x.shape}")
    m = np.asarray(mean, dtype=np.float32).reshape(3, 1, 1)
    s = np.asarray(std, dtype=np.float32).reshape(3, 1, 1)
    chw = np.moveaxis(x, -1, -3).astype(np.float32)
    return np.ascontiguousarray((chw / np.float32(pixel_range) - m) / s, dtype=np.float32)
