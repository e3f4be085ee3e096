"""Distances of Aligned-ReID: Euclidean global distances and the aligned local distance.

The aligned local distance of two images is the length of the shortest path from stripe pair
(0, 0) to (S-1, S-1) through their stripe distance matrix, moving down or right only.
"""

from __future__ import annotations

import torch


def euclidean_distances(a: torch.Tensor, b: torch.Tensor, eps: float = 1e-12) -> torch.Tensor:
    """(N, D), (M, D) -> (N, M) Euclidean distances (differentiable at zero)."""
    squared = (a * a).sum(1, keepdim=True) + (b * b).sum(1)[None, :] - 2.0 * a @ b.T
    return squared.clamp_min(eps).sqrt()


def stripe_distances(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """(P, S, D), (P, T, D) -> (P, S, T): pair p's stripe distances, normalised to [0, 1) by
    (e^d - 1) / (e^d + 1) = tanh(d / 2) as in the paper."""
    diff = a[:, :, None, :] - b[:, None, :, :]
    d = (diff * diff).sum(-1).clamp_min(1e-12).sqrt()
    return torch.tanh(d / 2.0)


def shortest_path_length(dist: torch.Tensor) -> torch.Tensor:
    """(..., S, T) -> (...): min-sum monotone path from (0, 0) to (S-1, T-1), vectorised over
    the leading dimensions (dynamic programming, one row at a time)."""
    rows, cols = dist.shape[-2], dist.shape[-1]
    prev: list[torch.Tensor] = []
    for i in range(rows):
        current: list[torch.Tensor] = []
        for j in range(cols):
            d = dist[..., i, j]
            if i == 0 and j == 0:
                current.append(d)
            elif i == 0:
                current.append(current[j - 1] + d)
            elif j == 0:
                current.append(prev[0] + d)
            else:
                current.append(torch.minimum(prev[j], current[j - 1]) + d)
        prev = current
    return prev[-1]


def aligned_local_distance(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """(P, S, D), (P, S, D) local features -> (P,) aligned distances of pairs (a[p], b[p])."""
    return shortest_path_length(stripe_distances(a, b))


def aligned_local_distance_matrix(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """(N, S, D), (M, S, D) -> (N, M) aligned local distances of all pairs."""
    n, m = a.shape[0], b.shape[0]
    left = a[:, None].expand(n, m, *a.shape[1:]).reshape(n * m, *a.shape[1:])
    right = b[None].expand(n, m, *b.shape[1:]).reshape(n * m, *b.shape[1:])
    return aligned_local_distance(left, right).reshape(n, m)
