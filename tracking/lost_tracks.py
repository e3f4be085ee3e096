"""Ended tracks kept for re-identification (not in the paper).

A confirmed track that ends after ``lifecycle.n_term`` misses leaves its id, appearance feature
and last matched ground position here for ``lifecycle.reid_window_s`` seconds. When a new track
is confirmed, it takes the id of the ended track that looks like it (the appearance fit's
log-likelihood ratio at least ``lifecycle.reid_min_llr``) and that it could have walked to
(``reid_radius_m + reid_max_speed_mps x elapsed``), one ended track per new track (Hungarian on
the feature distance). A person the detector loses for longer than ``n_term`` frames keeps one
id, while the tracker no longer holds a coasting track whose widening gate takes other people's
detections.

Frames: positions are the tracker's ground frame (x, y in metres); times are seconds on the
tracker's clock (``FrameClock``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

FloatArray = NDArray[np.float64]


def max_feature_distance2(offset: float, temperature: float, min_llr: float) -> float:
    """The squared feature distance at which the appearance LLR ``-(d2 - offset) / T`` equals
    ``min_llr``: pairs nearer than this are at least ``exp(min_llr)`` times likelier the same
    person (tracking/appearance_llr.py)."""
    return offset - min_llr * temperature


@dataclass
class LostTracks:
    """K ended tracks: ids (K,) int64, feat (K, F), xy (K, 2) last matched ground position (m),
    t (K,) time of that match (s)."""

    ids: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    feat: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    xy: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    t: FloatArray = field(default_factory=lambda: np.zeros(0))

    def __len__(self) -> int:
        return len(self.ids)

    def add(self, ids: np.ndarray, feat: FloatArray, xy: FloatArray, t: FloatArray) -> None:
        """Keep these ended tracks; rows without a finite feature cannot be re-identified."""
        ok = np.isfinite(feat).all(axis=1)
        if not ok.any():
            return
        if not len(self):
            self.feat = np.zeros((0, feat.shape[1]))
        self.ids = np.concatenate([self.ids, ids[ok]])
        self.feat = np.concatenate([self.feat, feat[ok]])
        self.xy = np.concatenate([self.xy, xy[ok]])
        self.t = np.concatenate([self.t, t[ok]])

    def _keep(self, keep: np.ndarray) -> None:
        self.ids, self.feat, self.xy, self.t = (
            self.ids[keep],
            self.feat[keep],
            self.xy[keep],
            self.t[keep],
        )

    def expire(self, now: float, window_s: float) -> None:
        """Forget the tracks last matched more than ``window_s`` seconds before ``now``."""
        if len(self):
            self._keep(now - self.t <= window_s)

    def claim(
        self,
        feat: FloatArray,
        xy: FloatArray,
        now: float,
        max_d2: float,
        radius_m: float,
        max_speed_mps: float,
    ) -> NDArray[np.int64]:
        """(N,) the ended id each of N new tracks (feat (N, F), xy (N, 2)) takes, -1 for none;
        the claimed tracks leave the pool."""
        out = np.full(len(feat), -1, dtype=np.int64)
        if not len(self) or not len(feat):
            return out
        d2 = ((feat[:, None, :] - self.feat[None, :, :]) ** 2).sum(axis=2)
        reach = radius_m + max_speed_mps * (now - self.t)
        near = np.linalg.norm(xy[:, None, :] - self.xy[None, :, :], axis=2) <= reach[None, :]
        ok = near & (d2 <= max_d2) & np.isfinite(d2)
        if not ok.any():
            return out
        r, c = linear_sum_assignment(np.where(ok, d2, 1e9))
        good = ok[r, c]
        r, c = r[good], c[good]
        out[r] = self.ids[c]
        keep = np.ones(len(self), dtype=bool)
        keep[c] = False
        self._keep(keep)
        return out
