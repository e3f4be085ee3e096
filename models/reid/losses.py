"""Aligned-ReID's training losses: batch-hard triplet losses on the global and the aligned local
distance, plus identity classification (softmax cross-entropy)."""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from models.reid.distances import aligned_local_distance, euclidean_distances
from models.reid.model import ReIDOutput


def batch_hard_pairs(dist: torch.Tensor, labels: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """For each anchor of the (B, B) distance matrix: the index of its farthest positive (same
    label, itself allowed only when it has no other) and of its nearest negative."""
    same = labels[:, None] == labels[None, :]
    if bool(same.all()):
        raise ValueError("batch-hard mining needs at least two identities in a batch")
    eye = torch.eye(len(labels), dtype=torch.bool, device=labels.device)
    positive_mask = same & ~eye
    lonely = ~positive_mask.any(1)
    positive_mask = positive_mask | (eye & lonely[:, None])
    hardest_positive = dist.masked_fill(~positive_mask, float("-inf")).argmax(1)
    hardest_negative = dist.masked_fill(same, float("inf")).argmin(1)
    return hardest_positive, hardest_negative


def triplet_hinge(d_ap: torch.Tensor, d_an: torch.Tensor, margin: float) -> torch.Tensor:
    return F.relu(d_ap - d_an + margin).mean()


@dataclass
class ReIDLossWeights:
    """Aligned-ReID trains with equal weights on the three terms; margin 0.3 for both triplets."""

    global_triplet: float = 1.0
    local_triplet: float = 1.0
    identity: float = 1.0
    margin: float = 0.3
    # The paper mines hard pairs with the global distance only and reuses them for the local
    # loss ("global"); "local" mines on the aligned local distance instead (B^2 alignments).
    local_mining: str = "global"


def aligned_reid_loss(
    output: ReIDOutput, labels: torch.Tensor, weights: ReIDLossWeights
) -> dict[str, torch.Tensor]:
    """Loss terms and their weighted sum ``"loss"``; labels: (B,) int64 identity classes."""
    global_dist = euclidean_distances(output.global_features, output.global_features)
    pos, neg = batch_hard_pairs(global_dist, labels)
    anchors = torch.arange(len(labels), device=labels.device)
    global_loss = triplet_hinge(
        global_dist[anchors, pos], global_dist[anchors, neg], weights.margin
    )

    local = output.local_features
    if weights.local_mining == "local":
        from models.reid.distances import aligned_local_distance_matrix

        local_dist = aligned_local_distance_matrix(local, local)
        lpos, lneg = batch_hard_pairs(local_dist, labels)
        d_ap, d_an = local_dist[anchors, lpos], local_dist[anchors, lneg]
    elif weights.local_mining == "global":
        d_ap = aligned_local_distance(local, local[pos])
        d_an = aligned_local_distance(local, local[neg])
    else:
        raise ValueError(f"local_mining must be 'global' or 'local', got {weights.local_mining!r}")
    local_loss = triplet_hinge(d_ap, d_an, weights.margin)

    terms = {"triplet_global": global_loss, "triplet_local": local_loss}
    total = weights.global_triplet * global_loss + weights.local_triplet * local_loss
    if output.logits is not None and weights.identity > 0:
        id_loss = F.cross_entropy(output.logits, labels)
        terms["identity"] = id_loss
        total = total + weights.identity * id_loss
    terms["loss"] = total
    return terms
