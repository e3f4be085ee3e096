"""Person crops cut from the stitched panorama, seam-aware, resized for the re-id model."""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

from tracking.geometry.transforms import FloatArray


def crop_panorama(
    image: NDArray[np.uint8], boxes: FloatArray, out_hw: tuple[int, int]
) -> NDArray[np.uint8]:
    """(N, 4) xyxy panorama boxes -> (N, h, w, 3) uint8 crops resized to ``out_hw``.

    Columns wrap around the 360-degree seam (a box with x2 > W continues at column 0); rows are
    clipped to the image. Degenerate boxes (under one pixel) give a crop of the nearest pixel.
    """
    h_img, w_img = image.shape[:2]
    oh, ow = out_hw
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    out = np.zeros((len(b), oh, ow, 3), dtype=np.uint8)
    for i, (x1, y1, x2, y2) in enumerate(b):
        c0 = int(np.floor(x1))
        c1 = max(int(np.ceil(x2)), c0 + 1)
        r0 = int(np.clip(np.floor(y1), 0, h_img - 1))
        r1 = int(np.clip(np.ceil(y2), r0 + 1, h_img))
        cols = np.mod(np.arange(c0, c1), w_img)
        patch = image[r0:r1][:, cols]
        out[i] = cv2.resize(patch, (ow, oh), interpolation=cv2.INTER_LINEAR)
    return out
