"""Aligned-ReID: the 2D appearance feature of the detection block."""

from __future__ import annotations

import os

from models.reid.model import AlignedReID, ReIDOutput


def build_reid(
    backbone: str = "mobilenet_v2",
    num_classes: int = 0,
    num_stripes: int = 8,
    local_dim: int = 128,
    weights: str | os.PathLike[str] | None = None,
    last_stride: int = 1,
) -> AlignedReID:
    """The registry builder of kind ``"reid"`` (see ``AlignedReID`` for the arguments)."""
    return AlignedReID(
        backbone=backbone,
        num_classes=num_classes,
        num_stripes=num_stripes,
        local_dim=local_dim,
        weights=weights,
        last_stride=last_stride,
    )


__all__ = ["AlignedReID", "ReIDOutput", "build_reid"]
