"""Triplet loss with FaceNet's semi-hard negative mining (Schroff et al., CVPR 2015).

For every anchor-positive pair (a, p) of one identity in the batch, a *semi-hard* negative n is
one farther from a than p but still within the margin: ``d(a, p) < d(a, n) < d(a, p) + margin``.
Each pair takes its hardest semi-hard negative (the closest one); the triplet's loss is
``d(a, p) - d(a, n) + margin``. Pairs with no semi-hard negative contribute nothing (FaceNet
avoids hard negatives, which collapse the embedding early in training).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor, nn


@dataclass
class MinedTriplets:
    """(T,) anchor, positive and negative row indices of the mined triplets."""

    anchor: Tensor
    positive: Tensor
    negative: Tensor


def pairwise_distances(embeddings: Tensor, squared: bool) -> Tensor:
    """(B, B) Euclidean (or squared Euclidean) distances between rows of (B, D) embeddings."""
    # |a|^2 + |b|^2 - 2 a.b: a (B, B) matrix product instead of a (B, B, D) difference (which
    # took ~40x longer for the residual fusion's 1536-d embeddings); clamped at 0 against
    # rounding, diagonal exactly 0 (and out of the gradient)
    sq = (embeddings * embeddings).sum(-1)
    off = ~torch.eye(len(embeddings), dtype=torch.bool, device=embeddings.device)
    d2 = (sq[:, None] + sq[None, :] - 2.0 * embeddings @ embeddings.T).clamp(min=0.0) * off
    if squared:
        return d2
    # the sqrt's gradient is infinite at 0: keep the diagonal (and duplicates, whose d2 the
    # product leaves at rounding level rather than 0) out of it
    return torch.sqrt(d2.clamp(min=1e-12)) * (d2 > 1e-12)


def mine_semihard(dist: Tensor, labels: Tensor, margin: float) -> MinedTriplets:
    """The hardest semi-hard negative for each anchor-positive pair, from (B, B) distances."""
    same = labels[:, None] == labels[None, :]
    eye = torch.eye(len(labels), dtype=torch.bool, device=labels.device)
    a_idx, p_idx = torch.nonzero(same & ~eye, as_tuple=True)
    d_ap = dist[a_idx, p_idx]
    d_an = dist[a_idx]  # (P, B)
    semi = (~same[a_idx]) & (d_an > d_ap[:, None]) & (d_an < d_ap[:, None] + margin)
    masked = torch.where(semi, d_an, torch.full_like(d_an, float("inf")))
    n_idx = masked.argmin(dim=1)
    keep = semi.any(dim=1)
    return MinedTriplets(a_idx[keep], p_idx[keep], n_idx[keep])


class SemiHardTripletLoss(nn.Module):
    """FaceNet triplet loss on L2-normalised embeddings.

    margin: FaceNet's 0.2 (tf-addons' TripletSemiHardLoss defaults to 1.0; set it explicitly).
    squared: FaceNet measures squared Euclidean distance; False uses plain Euclidean.
    """

    def __init__(self, margin: float = 0.2, squared: bool = True) -> None:
        super().__init__()
        if margin <= 0:
            raise ValueError(f"SemiHardTripletLoss: margin must be > 0, got {margin}")
        self.margin = margin
        self.squared = squared

    def forward(self, embeddings: Tensor, labels: Tensor) -> tuple[Tensor, int]:
        """Mean loss over the mined triplets (0 when none) and how many were mined."""
        dist = pairwise_distances(embeddings, self.squared)
        t = mine_semihard(dist.detach(), labels, self.margin)
        if len(t.anchor) == 0:
            return embeddings.sum() * 0.0, 0
        loss = dist[t.anchor, t.positive] - dist[t.anchor, t.negative] + self.margin
        return loss.clamp(min=0).mean(), len(t.anchor)
