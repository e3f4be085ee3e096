"""Murty's algorithm: the k lowest-cost complete assignments of a rectangular cost matrix.

Every row is assigned to a distinct column (rows <= columns); ``inf`` marks a forbidden pair.
Each subproblem is solved by ``scipy.optimize.linear_sum_assignment``; the solution space is
partitioned by fixing the first rows of the parent's solution and excluding the next pair.
"""

from __future__ import annotations

import heapq

import numpy as np
from scipy.optimize import linear_sum_assignment

from tracking.geometry.transforms import FloatArray


def _solve(
    cost: FloatArray, forced: dict[int, int], excluded: list[tuple[int, int]]
) -> tuple[float, np.ndarray] | None:
    """Best assignment under constraints; None when infeasible."""
    n, m = cost.shape
    c = cost.copy()
    for r, col in excluded:
        c[r, col] = np.inf
    free_rows = np.array([r for r in range(n) if r not in forced], dtype=np.int64)
    used = set(forced.values())
    free_cols = np.array([j for j in range(m) if j not in used], dtype=np.int64)
    assignment = np.full(n, -1, dtype=np.int64)
    total = 0.0
    for r, col in forced.items():
        if not np.isfinite(c[r, col]):
            return None
        assignment[r] = col
        total += c[r, col]
    if len(free_rows):
        if len(free_cols) < len(free_rows):
            return None
        sub = c[np.ix_(free_rows, free_cols)]
        finite = np.isfinite(sub)
        if not finite.any(axis=1).all():
            return None
        big = (np.abs(sub[finite]).max() + 1.0) * (len(free_rows) + 1) * 2.0
        rows, cols = linear_sum_assignment(np.where(finite, sub, big))
        if not finite[rows, cols].all():
            return None
        assignment[free_rows[rows]] = free_cols[cols]
        total += float(sub[rows, cols].sum())
    return total, assignment


def k_best_assignments(cost: FloatArray, k: int) -> tuple[FloatArray, np.ndarray]:
    """The ``k`` best assignments, ascending cost: costs (K,), assignments (K, n_rows) columns.

    K < k when fewer feasible assignments exist. cost: (n_rows, n_cols), n_rows <= n_cols.
    """
    cost = np.asarray(cost, dtype=np.float64)
    n = cost.shape[0]
    if cost.ndim != 2 or n > cost.shape[1]:
        raise ValueError(f"k_best_assignments: need (n, m) with n <= m, got {cost.shape}")
    out_cost: list[float] = []
    out_assn: list[np.ndarray] = []
    first = _solve(cost, {}, [])
    if first is None or k <= 0:
        return np.zeros(0), np.zeros((0, n), dtype=np.int64)
    tie = 0
    heap: list = [(first[0], tie, first[1], {}, [])]
    while heap and len(out_cost) < k:
        total, _, assn, forced, excluded = heapq.heappop(heap)
        out_cost.append(total)
        out_assn.append(assn)
        if len(out_cost) == k:
            break
        free = [r for r in range(n) if r not in forced]
        child_forced = dict(forced)
        for r in free:
            child = _solve(cost, child_forced, [*excluded, (r, int(assn[r]))])
            if child is not None:
                tie += 1
                heapq.heappush(
                    heap,
                    (child[0], tie, child[1], dict(child_forced), [*excluded, (r, int(assn[r]))]),
                )
            child_forced[r] = int(assn[r])
    return np.array(out_cost), np.stack(out_assn)
