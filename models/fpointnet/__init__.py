"""Frustum PointNet v1: 3D boxes and 3D shape features from the LiDAR frustum of a 2D box."""

from __future__ import annotations

from pathlib import Path

from models.fpointnet.box_coder import box_corners, decode_heading, encode_heading
from models.fpointnet.loss import FPointNetLossWeights, FPointNetTargets, fpointnet_loss
from models.fpointnet.model import FPointNet, FPointNetOutput
from models.weights import read_state_dict

__all__ = [
    "FPointNet",
    "FPointNetLossWeights",
    "FPointNetOutput",
    "FPointNetTargets",
    "box_corners",
    "build_fpointnet",
    "decode_boxes",
    "decode_heading",
    "encode_heading",
    "fpointnet_loss",
]


def build_fpointnet(
    class_names: list[str],
    size_clusters: list[list[float]],
    in_channels: int = 4,
    num_heading_bins: int = 12,
    num_object_points: int = 512,
    feature_dim: int = 256,
    dropout: float = 0.5,
    width: float = 1.0,
    weights: str | Path | None = None,
) -> FPointNet:
    """Build F-PointNet; ``weights`` is None (random init) or a safetensors / state-dict path."""
    model = FPointNet(
        class_names=list(class_names),
        size_clusters=[list(map(float, s)) for s in size_clusters],
        in_channels=in_channels,
        num_heading_bins=num_heading_bins,
        num_object_points=num_object_points,
        feature_dim=feature_dim,
        dropout=dropout,
        width=width,
    )
    if weights is not None:
        model.load_state_dict(read_state_dict(weights))
    return model


def decode_boxes(model: FPointNet, out: FPointNetOutput):
    """(B, 7) float64 numpy boxes [x, y, z, l, w, h, yaw] in the frustum frame (argmax bins)."""
    return model.decode(out)[0].double().cpu().numpy()
