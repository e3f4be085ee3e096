"""F-PointNet's box parametrisation: heading bins + residuals, one size cluster per class + residuals.

Boxes here live in the *frustum frame* (z-up, the 2D box's centre ray along +x; see
``tracking.geometry.frustum``) as ``[x, y, z, l, w, h, yaw]``. The heading bins split [0, 2 pi)
into ``num_bins`` equal sectors centred on ``k * 2 pi / num_bins``.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import Tensor

from tracking.geometry.boxes import UNIT_CORNERS

# the corner order of tracking.geometry.boxes.box3d_corners, so losses and metrics agree
_UNIT_CORNERS = torch.from_numpy(UNIT_CORNERS)


def encode_heading(yaw: Tensor, num_bins: int) -> tuple[Tensor, Tensor]:
    """(B,) yaw radians -> (B,) bin index int64, (B,) residual radians in [-pi/NB, pi/NB)."""
    width = 2.0 * math.pi / num_bins
    shifted = torch.remainder(yaw + width / 2.0, 2.0 * math.pi)
    cls = torch.clamp((shifted / width).floor().long(), 0, num_bins - 1)
    residual = shifted - cls.to(yaw.dtype) * width - width / 2.0
    return cls, residual


def decode_heading(cls: Tensor, residual: Tensor, num_bins: int) -> Tensor:
    """Bin index + residual -> yaw radians wrapped to [-pi, pi)."""
    yaw = cls.to(residual.dtype) * (2.0 * math.pi / num_bins) + residual
    return torch.remainder(yaw + math.pi, 2.0 * math.pi) - math.pi


def box_corners(center: Tensor, size_lwh: Tensor, yaw: Tensor) -> Tensor:
    """(B, 3), (B, 3), (B,) -> (B, 8, 3) corners; differentiable twin of ``box3d_corners``."""
    local = _UNIT_CORNERS.to(center)[None] * size_lwh[:, None, :]
    c, s = torch.cos(yaw)[:, None], torch.sin(yaw)[:, None]
    x = c * local[..., 0] - s * local[..., 1]
    y = s * local[..., 0] + c * local[..., 1]
    return torch.stack([x, y, local[..., 2]], dim=-1) + center[:, None, :]


def check_size_clusters(class_names: list[str], size_clusters: list[list[float]]) -> np.ndarray:
    """(K, 3) mean [l, w, h] per class, metres; raise ValueError naming the bad class."""
    arr = np.asarray(size_clusters, dtype=np.float64)
    if arr.shape != (len(class_names), 3):
        raise ValueError(
            f"size_clusters: expected one [l, w, h] per class {class_names}, got shape {arr.shape}"
        )
    for name, row in zip(class_names, arr, strict=True):
        if not np.isfinite(row).all() or (row <= 0).any():
            raise ValueError(f"size_clusters: class '{name}' needs positive [l, w, h], got {row}")
    return arr
