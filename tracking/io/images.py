"""Image files for the readers: decoded RGB arrays, and sizes read from the header alone."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from tracking.io.errors import DataFormatError, require_file


def read_image_rgb(path: str | Path) -> NDArray[np.uint8]:
    """(H, W, 3) uint8 RGB (PNG/JPEG). ``DataFormatError`` when the file does not decode."""
    import cv2  # kept local: only callers that decode images pay for OpenCV's import

    p = require_file(path, "image")
    bgr = cv2.imdecode(np.frombuffer(p.read_bytes(), dtype=np.uint8), cv2.IMREAD_COLOR)
    if bgr is None:
        raise DataFormatError(p, "not a decodable PNG/JPEG image")
    return np.ascontiguousarray(bgr[:, :, ::-1])


def png_size(path: str | Path) -> tuple[int, int]:
    """(width, height) of a PNG from its IHDR chunk, without decoding the pixels."""
    p = require_file(path, "PNG image")
    with p.open("rb") as fh:
        head = fh.read(24)
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        raise DataFormatError(p, "not a PNG file (no IHDR header)")
    width, height = struct.unpack(">II", head[16:24])
    return int(width), int(height)
