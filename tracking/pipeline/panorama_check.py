"""The stitched panorama must be the image the calibration describes, or every 3D box is off.

The cylinder model (``CylindricalCamera``) maps a base-frame bearing to a panorama column
through the panorama's width and its centre row / focal length through its height: frames of
another size than calibrated, or a calibration that never stated the size (``read_jrdb_calibration``
falls back to JRDB's 3760x480 without ``defaults.yaml``), put frustums at the wrong bearing and
the 3D boxes metres away, silently. Both are refused here, where calibration and frames meet.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import yaml

from tracking.geometry.projection import CylindricalCamera
from tracking.sources.frame import SourceError

# where JRDB's calibration states the panorama's size
PANORAMA_SIZE_FILE = "defaults.yaml"
PANORAMA_SIZE_KEYS = ("image.width", "image.height")


class PanoramaCalibrationError(SourceError):
    """Panorama frames that the calibration does not describe (names the file and field)."""


def require_panorama_size_calibration(calib_dir: str | Path) -> tuple[int, int]:
    """The (width, height) in pixels that ``<calib_dir>/defaults.yaml`` states as
    ``image.width`` / ``image.height``; ``PanoramaCalibrationError`` naming the file and key
    when the file or a key is missing (the cylinder would then rest on a guessed size)."""
    path = Path(calib_dir) / PANORAMA_SIZE_FILE
    if not path.is_file():
        raise PanoramaCalibrationError(
            f"{path}: field '{PANORAMA_SIZE_KEYS[0]}': file not found; the stitched panorama's "
            f"size ({', '.join(PANORAMA_SIZE_KEYS)}) that defines its cylinder model is not "
            "calibrated, and a guessed size would put every 3D box off"
        )
    tree: Any = yaml.safe_load(path.read_text(encoding="utf-8"))
    size = []
    for key in PANORAMA_SIZE_KEYS:
        section, name = key.split(".")
        node = tree.get(section) if isinstance(tree, dict) else None
        value = node.get(name) if isinstance(node, dict) else None
        if value is None:
            raise PanoramaCalibrationError(
                f"{path}: field '{key}': missing; the stitched panorama's size defines its "
                "cylinder model"
            )
        size.append(int(value))
    return size[0], size[1]


def check_panorama_size(image: np.ndarray, camera: CylindricalCamera, image_name: str) -> None:
    """``PanoramaCalibrationError`` naming ``image_name``, the image's size and the calibrated
    one when the (H, W, ...) ``image`` is not ``camera.width`` x ``camera.height``."""
    height, width = int(image.shape[0]), int(image.shape[1])
    if (width, height) != (int(camera.width), int(camera.height)):
        raise PanoramaCalibrationError(
            f"{image_name}: field 'image': panorama is {width}x{height} pixels, the calibration "
            f"describes {camera.width}x{camera.height}; resize the images or give the "
            "calibration of these images"
        )


def frame_image_name(source: object, sequence: str, frame: int) -> str:
    """What names the panorama of ``frame`` in an error: its file for a JRDB-format folder
    source (``source.seq.image_path``), the bag and topic for a bag, else the sequence."""
    seq = getattr(source, "seq", None)
    if seq is not None and hasattr(seq, "image_path"):
        return f"{seq.image_path(frame, 'stitched')}: frame {frame}"
    path, topic = getattr(source, "path", None), getattr(source, "image_topic", None)
    if path is not None and topic is not None:
        return f"{path}: topic {topic}: frame {frame}"
    return f"{sequence}: frame {frame}"
