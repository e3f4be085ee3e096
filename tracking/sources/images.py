"""Image decoding shared by every source, so that a file and a bag holding the same bytes decode alike."""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

from tracking.sources.frame import SourceError


def decode_image(data: bytes | NDArray[np.uint8], where: str) -> NDArray[np.uint8]:
    """Encoded image bytes (JPEG/PNG) -> (H, W, 3) uint8 RGB; ``SourceError`` naming ``where``."""
    buf = np.frombuffer(bytes(data), dtype=np.uint8)
    bgr = cv2.imdecode(buf, cv2.IMREAD_COLOR) if buf.size else None
    if bgr is None:
        raise SourceError(f"{where}: field 'image': {buf.size} bytes do not decode as an image")
    return np.ascontiguousarray(bgr[:, :, ::-1])


def encode_jpeg(image_rgb: NDArray[np.uint8], quality: int = 95) -> bytes:
    """(H, W, 3) uint8 RGB -> JPEG bytes."""
    ok, buf = cv2.imencode(".jpg", image_rgb[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise SourceError("encode_jpeg: OpenCV could not encode the image")
    return buf.tobytes()
