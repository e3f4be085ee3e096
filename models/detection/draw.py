"""Pictures of detections for TensorBoard and for looking at results."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def draw_detections(
    image: NDArray[np.uint8],
    gt_boxes: NDArray,
    det_boxes: NDArray,
    det_scores: NDArray,
    min_score: float = 0.3,
) -> NDArray[np.uint8]:
    """(H, W, 3) uint8 RGB copy with ground truth in green and detections (score >= min_score)
    in red with their score. A panorama box across the seam (x2 > W) is drawn on both sides."""
    import cv2

    out = np.ascontiguousarray(image.copy())
    width = out.shape[1]

    def box(b: NDArray, colour: tuple[int, int, int], text: str | None) -> None:
        for shift in (0, -width) if b[2] > width else (0,):
            x1, y1, x2, y2 = (int(round(v)) for v in (b[0] + shift, b[1], b[2] + shift, b[3]))
            cv2.rectangle(out, (x1, y1), (x2, y2), colour, 1)
            if text:
                cv2.putText(
                    out, text, (x1, max(8, y1 + 8)), cv2.FONT_HERSHEY_SIMPLEX, 0.3, colour, 1
                )

    for b in np.asarray(gt_boxes, dtype=np.float64).reshape(-1, 4):
        box(b, (0, 255, 0), None)
    for b, s in zip(
        np.asarray(det_boxes).reshape(-1, 4), np.asarray(det_scores).reshape(-1), strict=True
    ):
        if s >= min_score:
            box(b, (255, 0, 0), f"{s:.2f}")
    return out
