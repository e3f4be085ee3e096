"""JRMOT's fusion MLP: three fully connected layers on [f2D, f3D] -> an L2-normalised embedding."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

INPUT_NORMS = ("none", "l2", "standardize_l2")
RESIDUALS = ("none", "inputs")


class FusionMLP(nn.Module):
    """(B, dim_2d) appearance + (B, dim_3d) shape features -> (B, out_dim) unit embedding.

    input_norm (a deviation from the paper, which says nothing on it; the re-id and F-PointNet
    features differ in scale and are both non-negative post-ReLU activations, so raw inputs
    start the MLP near a collapsed embedding):
      "none": raw features; "l2": each input L2-normalised;
      "standardize_l2": each dimension standardised with running training statistics
      (``BatchNorm1d`` without affine parameters, carried in the state dict), then each input
      L2-normalised.

    residual (a deviation from the paper's plain MLP; with ~60 training identities the plain MLP
    does not generalise past its better input, so the embedding starts at that input instead):
      "none": ``normalize(MLP(x))`` in ``out_dim`` dimensions (the paper);
      "inputs": ``normalize([g2d * normalize(f2d), g3d * normalize(f3d)] + MLP(x))`` in
      ``dim_2d + dim_3d`` dimensions (``out_dim`` must be None): learnable modality gains
      ``gains = (g2d, g3d)`` start at ``(1, init_3d_gain)`` and the MLP's last layer starts at
      zero, so with ``init_3d_gain=0`` the untrained embedding is the L2-normalised 2D feature
      (its ranking exactly) and training learns the 3D weight and a correction.
    """

    def __init__(
        self,
        dim_2d: int,
        dim_3d: int,
        hidden: tuple[int, int] = (512, 256),
        out_dim: int | None = 128,
        dropout: float = 0.1,
        input_norm: str = "standardize_l2",
        residual: str = "none",
        init_3d_gain: float = 0.0,
    ) -> None:
        super().__init__()
        if input_norm not in INPUT_NORMS:
            raise ValueError(
                f"FusionMLP: input_norm must be one of {INPUT_NORMS}, got {input_norm}"
            )
        if residual not in RESIDUALS:
            raise ValueError(f"FusionMLP: residual must be one of {RESIDUALS}, got {residual}")
        if residual == "inputs" and out_dim is not None:
            raise ValueError(
                f"FusionMLP: residual 'inputs' embeds in dim_2d + dim_3d = {dim_2d + dim_3d} "
                f"dimensions; set out_dim to None (got {out_dim})"
            )
        if residual == "none" and out_dim is None:
            raise ValueError("FusionMLP: out_dim is required when residual is 'none'")
        self.residual = residual
        if residual == "inputs":
            self.embedding_dim = dim_2d + dim_3d
        else:
            assert out_dim is not None  # residual "none" without out_dim was refused above
            self.embedding_dim = int(out_dim)
        self.dim_2d, self.dim_3d = dim_2d, dim_3d
        self.input_norm = input_norm
        self.standardize = (
            nn.BatchNorm1d(dim_2d + dim_3d, affine=False)
            if input_norm == "standardize_l2"
            else None
        )
        h1, h2 = hidden
        last = nn.Linear(h2, self.embedding_dim)
        self.layers = nn.Sequential(
            nn.Linear(dim_2d + dim_3d, h1),
            nn.ReLU(inplace=True),
            nn.Dropout(dropout),
            nn.Linear(h1, h2),
            nn.ReLU(inplace=True),
            last,
        )
        if residual == "inputs":
            self.gains = nn.Parameter(torch.tensor([1.0, float(init_3d_gain)]))
            nn.init.zeros_(last.weight)
            nn.init.zeros_(last.bias)

    def forward(self, f2d: Tensor, f3d: Tensor) -> Tensor:
        if f2d.shape[-1] != self.dim_2d or f3d.shape[-1] != self.dim_3d:
            raise ValueError(
                f"FusionMLP: expected f2d (B, {self.dim_2d}) and f3d (B, {self.dim_3d}), "
                f"got {tuple(f2d.shape)} and {tuple(f3d.shape)}"
            )
        raw2d, raw3d = f2d, f3d
        x = torch.cat([f2d, f3d], dim=-1)
        if self.standardize is not None:
            x = self.standardize(x)
        if self.input_norm != "none":
            a, b = x[:, : self.dim_2d], x[:, self.dim_2d :]
            x = torch.cat([F.normalize(a, dim=-1), F.normalize(b, dim=-1)], dim=-1)
        out = self.layers(x)
        if self.residual == "inputs":
            skip = torch.cat(
                [
                    self.gains[0] * F.normalize(raw2d, dim=-1),
                    self.gains[1] * F.normalize(raw3d, dim=-1),
                ],
                dim=-1,
            )
            out = skip + out
        return F.normalize(out, dim=-1)
