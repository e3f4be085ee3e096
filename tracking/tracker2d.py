"""The KITTI 2D variant: JPDA tracking of image boxes alone, state (x, y, w, h, vx, vy) in pixels.

(x, y) is the box centre, (w, h) its size, (vx, vy) the centre's velocity in pixels per second;
constant velocity. The association (2D Mahalanobis gate, clusters, 2D IoU / appearance cost,
JPDA marginals, Hungarian match with p_assn), the PDA update and the state machine are those of
the 3D tracker. Input: ``FrameInput.dets2d`` (a frame's ``dets3d`` is ignored).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tracking.config import TrackerConfig
from tracking.costs import appearance_cost, iou2d_cost
from tracking.gating import chi2_gate, mahalanobis_sq
from tracking.geometry.transforms import FloatArray
from tracking.jpda import gate_clusters, hungarian_matches, jpda_marginals
from tracking.kalman import pda_update
from tracking.lifecycle import CONFIRMED, DELETED, Lifecycle, birth_mask
from tracking.types import FrameInput, TrackerInputError, TrackSet

H2D = np.eye(4, 6)


def xyxy_to_cxcywh(b: FloatArray) -> FloatArray:
    return np.stack(
        [(b[:, 0] + b[:, 2]) / 2, (b[:, 1] + b[:, 3]) / 2, b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]],
        axis=1,
    )


def cxcywh_to_xyxy(s: FloatArray) -> FloatArray:
    return np.stack(
        [
            s[:, 0] - s[:, 2] / 2,
            s[:, 1] - s[:, 3] / 2,
            s[:, 0] + s[:, 2] / 2,
            s[:, 1] + s[:, 3] / 2,
        ],
        axis=1,
    )


@dataclass
class Pixel2DNoise:
    """Standard deviations in pixels (velocities: pixels/s), for the 2D variant."""

    init: tuple[float, ...] = (4.0, 4.0, 4.0, 4.0, 200.0, 200.0)
    process: tuple[float, ...] = (2.0, 2.0, 2.0, 2.0, 30.0, 30.0)
    measurement: tuple[float, ...] = (4.0, 4.0, 6.0, 6.0)


class Tracker2D:
    """Online 2D JPDA tracker for one sequence (``step(FrameInput) -> TrackSet``, boxes2d only)."""

    def __init__(self, config: TrackerConfig, noise: Pixel2DNoise | None = None) -> None:
        self.cfg = config
        self.noise = noise or Pixel2DNoise()
        self._R = np.diag(np.square(self.noise.measurement))
        self._gate = chi2_gate(config.association.gate_probability, 4)
        ac = config.association
        self._miss = -np.log(1.0 - ac.detection_prob)
        self._pair = -np.log(ac.detection_prob / ac.clutter_density)
        lc = config.lifecycle
        self.lifecycle = Lifecycle(lc.n_init, lc.n_term, lc.tentative_n_term)
        self.reset()

    def reset(self) -> None:
        self.x = np.zeros((0, 6))
        self.P = np.zeros((0, 6, 6))
        self.ids = np.zeros(0, dtype=np.int64)
        self.state = np.zeros(0, dtype=np.int64)
        self.hits = np.zeros(0, dtype=np.int64)
        self.misses = np.zeros(0, dtype=np.int64)
        self.score_sum = np.zeros(0)
        self.feat: FloatArray | None = None
        self._next_id = 1
        self._last: int | None = None

    def _keep(self, m: np.ndarray) -> None:
        for name in ("x", "P", "ids", "state", "hits", "misses", "score_sum"):
            setattr(self, name, getattr(self, name)[m])
        if self.feat is not None:
            self.feat = self.feat[m]

    def step(self, frame: FrameInput) -> TrackSet:
        f = int(frame.frame)
        if self._last is not None and f <= self._last:
            raise TrackerInputError(
                f"frame {f} given after frame {self._last}: frames must increase"
            )
        steps = 1 if self._last is None else f - self._last
        self._last = f
        d = frame.dets2d
        boxes = np.asarray(d.boxes, dtype=np.float64).reshape(-1, 4)
        scores = np.asarray(d.scores, dtype=np.float64).reshape(-1)
        ok = np.isfinite(boxes).all(1) & (boxes[:, 2] > boxes[:, 0]) & (boxes[:, 3] > boxes[:, 1])
        boxes, scores = boxes[ok], scores[ok]
        feats = None if d.features is None else np.asarray(d.features, dtype=np.float64)[ok]
        z = xyxy_to_cxcywh(boxes)
        dt = self.cfg.kalman.frame_period_s * steps
        F = np.eye(6)
        F[0, 4] = F[1, 5] = dt
        Q = np.diag(np.square(self.noise.process)) * steps
        self.x = self.x @ F.T
        self.P = F @ self.P @ F.T + Q
        T, M = len(self.x), len(z)
        matched = np.zeros(T, dtype=bool)
        gate = np.zeros((T, M), dtype=bool)
        if T and M:
            S = self.P[:, :4, :4] + self._R
            s_inv = np.linalg.inv(S)
            ti, dj = np.divmod(np.arange(T * M), M)
            nu = z[dj] - self.x[ti, :4]
            d2 = mahalanobis_sq(nu, s_inv, ti)
            okp = d2 <= self._gate
            ti, dj, nu = ti[okp], dj[okp], nu[okp]
            gate[ti, dj] = True
            if len(ti):
                ac = self.cfg.association
                C = np.zeros((T, M))
                raw = iou2d_cost(cxcywh_to_xyxy(self.x[ti, :4]), boxes[dj]) / ac.iou2d_temperature
                if (
                    ac.use_appearance
                    and ac.cost != "iou"
                    and feats is not None
                    and self.feat is not None
                ):
                    raw = appearance_cost(self.feat[ti], feats[dj]) / ac.appearance_temperature
                C[ti, dj] = raw + self._pair
                cl = gate_clusters(gate)
                beta, beta0 = jpda_marginals(
                    C, gate, np.full(T, self._miss), ac.m_best, method=ac.method,
                    exact_max_tracks=ac.exact_max_tracks, exact_max_events=ac.exact_max_events,
                    clusters=cl,
                )  # fmt: skip
                present = np.bincount(ti, minlength=T) > 0
                rows = np.flatnonzero(present)
                local = (np.cumsum(present) - 1)[ti]
                H = np.broadcast_to(H2D, (len(rows), 4, 6))
                self.x[rows], self.P[rows] = pda_update(
                    self.x[rows], self.P[rows], H, self._R, nu, local, beta[ti, dj], beta0[rows]
                )
                self.x[:, 2:4] = np.maximum(self.x[:, 2:4], 1.0)
                mt, md = hungarian_matches(beta, ac.p_assn, cl)
                matched[mt] = True
                self.score_sum[mt] += scores[md]
                if self.feat is not None and feats is not None:
                    self.feat[mt] = feats[md]
        self.state, self.hits, self.misses = self.lifecycle.advance(
            self.state, self.hits, self.misses, matched
        )
        self._keep(self.state != DELETED)
        if M:
            born = birth_mask(gate, scores, self.cfg.lifecycle.birth_min_score)
            n = int(born.sum())
            if n:
                x = np.zeros((n, 6))
                x[:, :4] = z[born]
                P = np.broadcast_to(np.diag(np.square(self.noise.init)), (n, 6, 6)).copy()
                st, h, m = self.lifecycle.born(n)
                self.x, self.P = np.concatenate([self.x, x]), np.concatenate([self.P, P])
                self.ids = np.concatenate([self.ids, np.arange(self._next_id, self._next_id + n)])
                self._next_id += n
                self.state = np.concatenate([self.state, st])
                self.hits = np.concatenate([self.hits, h])
                self.misses = np.concatenate([self.misses, m])
                self.score_sum = np.concatenate([self.score_sum, scores[born]])
                if feats is not None:
                    old = (
                        self.feat
                        if self.feat is not None
                        else np.full((len(self.x) - n, feats.shape[1]), np.nan)
                    )
                    self.feat = np.concatenate([old, feats[born]])
        oc = self.cfg.output
        keep = self.misses <= oc.max_misses
        if oc.confirmed_only:
            keep &= self.state == CONFIRMED
        mean = self.score_sum / np.maximum(self.hits, 1)
        keep &= mean >= oc.min_mean_score
        k = len(self.x[keep])
        return TrackSet(
            frame=f,
            ids=self.ids[keep].copy(),
            boxes=np.full((k, 7), np.nan),
            velocities=self.x[keep, 4:6].copy(),
            boxes2d=cxcywh_to_xyxy(self.x[keep, :4]),
            scores=mean[keep],
            confirmed=self.state[keep] == CONFIRMED,
            hits=self.hits[keep].copy(),
            updated=self.misses[keep] == 0,
        )
