"""Metric-learning losses shared by the fusion MLP (the re-id's batch-hard loss is in models/reid)."""

from models.losses.semihard_triplet import (
    MinedTriplets,
    SemiHardTripletLoss,
    mine_semihard,
    pairwise_distances,
)

__all__ = ["MinedTriplets", "SemiHardTripletLoss", "mine_semihard", "pairwise_distances"]
