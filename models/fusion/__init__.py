"""The fusion MLP: [2D appearance, 3D shape] features -> one L2-normalised embedding."""

from __future__ import annotations

from pathlib import Path

from models.fusion.metrics import RetrievalMetrics, cross_frame_retrieval
from models.fusion.model import FusionMLP
from models.weights import read_state_dict

__all__ = ["FusionMLP", "RetrievalMetrics", "build_fusion", "cross_frame_retrieval"]


def build_fusion(
    dim_2d: int,
    dim_3d: int,
    hidden: list[int] | tuple[int, int] = (512, 256),
    out_dim: int | None = 128,
    dropout: float = 0.1,
    input_norm: str = "standardize_l2",
    residual: str = "none",
    init_3d_gain: float = 0.0,
    weights: str | Path | None = None,
) -> FusionMLP:
    """Build the fusion MLP; ``weights`` is None (random init) or a safetensors / state-dict path."""
    sizes = tuple(int(h) for h in hidden)
    if len(sizes) != 2:
        raise ValueError(f"build_fusion: hidden needs two sizes (three layers), got {sizes}")
    model = FusionMLP(
        dim_2d, dim_3d, (sizes[0], sizes[1]), out_dim, dropout, input_norm, residual, init_3d_gain
    )
    if weights is not None:
        model.load_state_dict(read_state_dict(weights))
    return model
