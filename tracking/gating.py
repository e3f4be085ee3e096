"""Mahalanobis gating on sparse candidate pairs.

A cheap necessary condition picks candidate pairs first (d^T S^-1 d >= |d|^2 / lambda_max(S) and
lambda_max <= trace(S)), so the exact Mahalanobis distance is computed only for pairs that can
pass: the full (T, M) work is one vectorised distance matrix.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import chi2

from tracking.geometry.transforms import FloatArray


def chi2_gate(probability: float, dof: int) -> float:
    """Gate threshold on the squared Mahalanobis distance: the chi2(dof) quantile."""
    return float(chi2.ppf(probability, dof))


def candidate_pairs(
    track_pos: FloatArray, det_pos: FloatArray, s_trace: FloatArray, threshold: float
) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (t, j) that may pass the gate: |det_pos_j - track_pos_t|^2 <= threshold * trace(S_t).

    track_pos (T, k), det_pos (M, k): any subset of the measurement's coordinates;
    s_trace (T,): trace of the full innovation covariance.
    """
    d = det_pos[None, :, :] - track_pos[:, None, :]
    d2 = np.einsum("tmk,tmk->tm", d, d)
    ti, dj = np.nonzero(d2 <= threshold * s_trace[:, None])
    return ti, dj


def mahalanobis_sq(innov: FloatArray, s_inv: FloatArray, pair_track: np.ndarray) -> FloatArray:
    """(E,) nu^T S^-1 nu for residuals innov (E, D) and per-track inverses s_inv (T, D, D)."""
    return np.einsum("ei,eij,ej->e", innov, s_inv[pair_track], innov)
