"""Murty's algorithm: the k lowest-cost complete assignments of a rectangular cost matrix.

Every row is assigned to a distinct column (rows <= columns); ``inf`` marks a forbidden pair.
Each subproblem is solved by ``scipy.optimize.linear_sum_assignment``. A node of the search holds
its own reduced problem (the rows and columns not yet fixed, its excluded pairs set to inf); its
i-th child fixes the node solution's first i-1 free rows and excludes the i-th row's pair, so the
children partition the node's solution space minus its best solution.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from tracking.geometry.transforms import FloatArray


@dataclass
class _Node:
    cost: FloatArray  # (r, c) reduced problem, excluded pairs inf
    rows: np.ndarray  # (r,) original row of each reduced row
    cols: np.ndarray  # (c,) original column of each reduced column
    fixed: np.ndarray  # (n,) original columns of fixed rows, -1 where free
    fixed_cost: float
    sol: np.ndarray  # (r,) reduced column chosen per reduced row
    total: float


def _best(cost: FloatArray, big: float) -> tuple[float, np.ndarray] | None:
    """Best complete assignment of a reduced problem; None when infeasible."""
    if cost.shape[0] == 0:
        return 0.0, np.zeros(0, dtype=np.int64)
    finite = np.isfinite(cost)
    rows, cols = linear_sum_assignment(np.where(finite, cost, big))
    if not finite[rows, cols].all():
        return None
    return float(cost[rows, cols].sum()), cols


def _full_assignment(node: _Node) -> np.ndarray:
    out = node.fixed.copy()
    out[node.rows] = node.cols[node.sol]
    return out


def k_best_assignments(cost: FloatArray, k: int) -> tuple[FloatArray, np.ndarray]:
    """The ``k`` best assignments, ascending cost: costs (K,), assignments (K, n_rows) columns.

    K < k when fewer feasible assignments exist. cost: (n_rows, n_cols), n_rows <= n_cols.
    """
    cost = np.asarray(cost, dtype=np.float64)
    if cost.ndim != 2 or cost.shape[0] > cost.shape[1]:
        raise ValueError(f"k_best_assignments: need (n, m) with n <= m, got {cost.shape}")
    n, m = cost.shape
    finite = np.isfinite(cost)
    big = (float(np.abs(cost[finite]).max(initial=0.0)) + 1.0) * (n + 1) * 4.0
    first = _best(cost, big) if k > 0 and finite.any(axis=1).all() else None
    if first is None:
        return np.zeros(0), np.zeros((0, n), dtype=np.int64)
    root = _Node(cost, np.arange(n), np.arange(m), np.full(n, -1), 0.0, first[1], first[0])
    heap: list = [(root.total, 0, root)]
    tie = 1
    out_cost: list[float] = []
    out_assn: list[np.ndarray] = []
    while heap and len(out_cost) < k:
        total, _, node = heapq.heappop(heap)
        out_cost.append(total)
        out_assn.append(_full_assignment(node))
        if len(out_cost) == k:
            break
        r = len(node.rows)
        col_keep = np.ones(len(node.cols), dtype=bool)
        fixed = node.fixed.copy()
        fixed_cost = node.fixed_cost
        for i in range(r):
            # child i: rows < i fixed to the node's solution, pair (i, sol[i]) excluded
            sub = node.cost[i:][:, col_keep].copy()
            j_local = int(np.count_nonzero(col_keep[: node.sol[i]]))
            sub[0, j_local] = np.inf
            res = _best(sub, big)
            if res is not None:
                child = _Node(
                    sub,
                    node.rows[i:],
                    node.cols[col_keep],
                    fixed.copy(),
                    fixed_cost,
                    res[1],
                    fixed_cost + res[0],
                )
                heapq.heappush(heap, (child.total, tie, child))
                tie += 1
            fixed[node.rows[i]] = node.cols[node.sol[i]]
            fixed_cost += float(node.cost[i, node.sol[i]])
            col_keep[node.sol[i]] = False
    return np.array(out_cost), np.stack(out_assn)
