"""The JRMOT tracking block: ``Tracker.step(FrameInput) -> TrackSet``.

Per frame: predict every track (constant velocity); round 1 associates tracks with 3D detections
(Mahalanobis gate, clusters, appearance or 3D IoU cost chosen per cluster by lower entropy, JPDA
marginals) and runs the dual PDA update (3D box, then the 2D box through the camera model);
round 2 associates the tracks left unmatched with 2D-only detections (2D IoU, PDA EKF update);
then the state machine in ``tracking.lifecycle`` runs, detections outside every gate start
tentative tracks, and the output rule picks the tracks to report.

One instance tracks one sequence; track ids come from its own counter.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from tracking import kalman
from tracking.box_models import BoxModel, CylindricalBoxModel, ScaledHullModel
from tracking.config import TrackerConfig
from tracking.costs import appearance_cost, iou2d_cost, iou3d_cost
from tracking.gating import candidate_pairs, chi2_gate, mahalanobis_sq
from tracking.geometry.boxes import BOX2D_FIELDS, BOX3D_FIELDS
from tracking.geometry.transforms import FloatArray
from tracking.jpda import (
    Clusters,
    gate_clusters,
    hungarian_matches,
    jpda_marginals,
    row_entropy,
)
from tracking.lifecycle import CONFIRMED, DELETED, Lifecycle, birth_mask
from tracking.types import Detections2D, Detections3D, FrameInput, TrackerInputError, TrackSet

log = logging.getLogger(__name__)

MIN_SIZE = 0.05  # metres; a PDA update must not shrink a box to zero or below


def _rows_of(pair_track: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Distinct sorted rows of ``pair_track`` and each pair's index into them (np.unique, faster)."""
    present = np.bincount(pair_track, minlength=n) > 0
    rows = np.flatnonzero(present)
    lookup = np.cumsum(present) - 1
    return rows, lookup[pair_track]


def _choose_cost(
    mode: str,
    app: FloatArray,
    iou_cost: Callable[[], FloatArray],
    marginals: Callable[[FloatArray], tuple[FloatArray, FloatArray]],
    clusters: Clusters,
    pair_track: np.ndarray,
) -> tuple[FloatArray, FloatArray]:
    """Marginals from the appearance cost ('appearance'), or per cluster whichever of appearance
    and IoU gives the lower entropy ('entropy', the paper's rule).

    app: (E,) appearance pair costs, NaN where a track has no feature yet: a cluster holding such
    a pair uses the IoU cost.
    """
    finite = np.isfinite(app)
    beta_a, beta0_a = marginals(np.where(finite, app, 0.0))
    bad_cl = np.unique(clusters.track_label[pair_track[~finite]])
    beta, beta0 = marginals(iou_cost())
    if mode == "appearance":
        use_a = np.ones(clusters.n, dtype=bool)
    else:
        h_a = np.bincount(clusters.track_label, row_entropy(beta_a, beta0_a), clusters.n)
        h_i = np.bincount(clusters.track_label, row_entropy(beta, beta0), clusters.n)
        use_a = h_a < h_i
    use_a[bad_cl] = False
    rows = use_a[clusters.track_label]
    beta[rows], beta0[rows] = beta_a[rows], beta0_a[rows]
    return beta, beta0


@dataclass
class _Tracks:
    """The tracker's live tracks as aligned arrays (T rows)."""

    x: FloatArray  # (T, 9) state
    P: FloatArray  # (T, 9, 9)
    ids: np.ndarray  # (T,) int64
    state: np.ndarray  # (T,) int64 lifecycle state
    hits: np.ndarray  # (T,) int64
    misses: np.ndarray  # (T,) int64 consecutive
    score_sum: FloatArray  # (T,) sum of matched detection scores
    feat: FloatArray | None  # (T, F) appearance, NaN rows unknown
    feat2d: FloatArray | None  # (T, F2) 2D appearance (for 2D-only detections), NaN rows unknown
    box2d: FloatArray  # (T, 4) 2D box of this frame's matched detection, NaN if none
    box3d: FloatArray  # (T, 7) 3D box of this frame's matched detection, NaN if none
    matched: np.ndarray  # (T,) bool, matched in the current frame

    @staticmethod
    def empty(feat_dim: int | None) -> _Tracks:
        return _Tracks(
            np.zeros((0, 9)),
            np.zeros((0, 9, 9)),
            np.zeros(0, dtype=np.int64),
            np.zeros(0, dtype=np.int64),
            np.zeros(0, dtype=np.int64),
            np.zeros(0, dtype=np.int64),
            np.zeros(0),
            None if feat_dim is None else np.zeros((0, feat_dim)),
            None,
            np.zeros((0, 4)),
            np.zeros((0, 7)),
            np.zeros(0, dtype=bool),
        )

    def select(self, keep: np.ndarray) -> _Tracks:
        return _Tracks(
            self.x[keep],
            self.P[keep],
            self.ids[keep],
            self.state[keep],
            self.hits[keep],
            self.misses[keep],
            self.score_sum[keep],
            None if self.feat is None else self.feat[keep],
            None if self.feat2d is None else self.feat2d[keep],
            self.box2d[keep],
            self.box3d[keep],
            self.matched[keep],
        )

    def append(self, other: _Tracks) -> _Tracks:
        def cat(a, b):
            return np.concatenate([a, b])

        def cat_feat(a: FloatArray | None, b: FloatArray | None) -> FloatArray | None:
            if a is None and b is None:
                return None
            some = a if a is not None else b
            assert some is not None
            dim = some.shape[1]
            fa = a if a is not None else np.full((len(self.x), dim), np.nan)
            fb = b if b is not None else np.full((len(other.x), dim), np.nan)
            return cat(fa, fb)

        return _Tracks(
            cat(self.x, other.x),
            cat(self.P, other.P),
            cat(self.ids, other.ids),
            cat(self.state, other.state),
            cat(self.hits, other.hits),
            cat(self.misses, other.misses),
            cat(self.score_sum, other.score_sum),
            cat_feat(self.feat, other.feat),
            cat_feat(self.feat2d, other.feat2d),
            cat(self.box2d, other.box2d),
            cat(self.box3d, other.box3d),
            cat(self.matched, other.matched),
        )


@dataclass
class TrackerStats:
    """Counters of what the tracker skipped or did (for logs and benchmarks)."""

    frames: int = 0
    skipped_rows_3d: int = 0
    skipped_rows_2d: int = 0
    dropped_boxes2d: int = 0
    multi_track_clusters: int = 0  # clusters of two or more tracks (round 1)
    largest_cluster: int = 0  # most tracks in one round-1 cluster
    births: int = 0


class Tracker:
    """Online JRMOT tracker for one sequence.

    ``box_model`` maps ground-frame 3D boxes to image boxes (``PinholeBoxModel`` for KITTI,
    ``CylindricalBoxModel`` for JRDB); without one the 2D update and the 2D-only round are off.
    """

    def __init__(self, config: TrackerConfig, box_model: BoxModel | None = None) -> None:
        self.cfg = config
        kc = config.kalman
        su, sv = (float(v) for v in kc.hull_scale_2d)
        if box_model is not None and (su, sv) != (1.0, 1.0):
            box_model = ScaledHullModel(box_model, su, sv)
        self.box_model = box_model
        self._R3 = np.diag(np.square(kc.meas_std_3d))
        self._R2 = np.eye(4) * kc.meas_std_2d_px**2
        ac = config.association
        self._gate3 = chi2_gate(ac.gate_probability, 7)
        self._gate2 = chi2_gate(ac.gate_probability, 4)
        self._miss = -np.log(1.0 - ac.detection_prob)
        self._pair = -np.log(ac.detection_prob / ac.clutter_density)
        self.lifecycle = Lifecycle(
            config.lifecycle.n_init, config.lifecycle.n_term, config.lifecycle.tentative_n_term
        )
        self.reset()

    def reset(self) -> None:
        self._tracks = _Tracks.empty(None)
        self._next_id = 1
        self._last_frame: int | None = None
        self._feat_dim: int | None = None
        self._feat2d_dim: int | None = None
        self.stats = TrackerStats()

    # ------------------------------------------------------------------ input checks
    def _bad(self, msg: str, kind: str) -> None:
        if self.cfg.on_bad_detection == "raise":
            raise TrackerInputError(msg)
        setattr(self.stats, kind, getattr(self.stats, kind) + 1)
        log.warning("skipped: %s", msg)

    def _clean3d(self, d: Detections3D, frame: int) -> Detections3D:
        boxes = np.asarray(d.boxes, dtype=np.float64)
        if boxes.size == 0:
            boxes = boxes.reshape(0, 7)
        if boxes.ndim != 2 or boxes.shape[1] != 7:
            raise TrackerInputError(
                f"frame {frame}: dets3d.boxes must be (N, 7) [x, y, z, l, w, h, yaw], got {boxes.shape}"
            )
        n = len(boxes)
        scores = np.asarray(d.scores, dtype=np.float64).reshape(-1)
        if len(scores) != n:
            raise TrackerInputError(
                f"frame {frame}: dets3d.scores has {len(scores)} rows, boxes {n}"
            )
        keep = np.ones(n, dtype=bool)
        bad = ~np.isfinite(boxes)
        bad[:, 3:6] |= ~(boxes[:, 3:6] > 0)
        for row in np.nonzero(bad.any(axis=1) | ~np.isfinite(scores))[0]:
            cols = np.nonzero(bad[row])[0]
            what = (
                f"field '{BOX3D_FIELDS[cols[0]]}' = {boxes[row, cols[0]]} (finite, sizes > 0)"
                if len(cols)
                else f"score = {scores[row]}"
            )
            self._bad(f"frame {frame}: 3D detection row {row} {what}", "skipped_rows_3d")
            keep[row] = False
        feats = d.features
        if feats is not None:
            feats = np.asarray(feats, dtype=np.float64)
            if feats.ndim != 2 or len(feats) != n:
                raise TrackerInputError(
                    f"frame {frame}: dets3d.features must be (N={n}, F), got {feats.shape}"
                )
            if self._feat_dim is None and n:
                self._feat_dim = feats.shape[1]
            if n and feats.shape[1] != self._feat_dim:
                raise TrackerInputError(
                    f"frame {frame}: dets3d.features has length {feats.shape[1]}, "
                    f"earlier frames had {self._feat_dim}"
                )
            for row in np.nonzero(keep & ~np.isfinite(feats).all(axis=1))[0]:
                self._bad(
                    f"frame {frame}: 3D detection row {row} feature not finite", "skipped_rows_3d"
                )
                keep[row] = False
        b2 = d.boxes2d
        if b2 is not None:
            b2 = np.asarray(b2, dtype=np.float64).copy()
            if b2.shape != (n, 4):
                raise TrackerInputError(
                    f"frame {frame}: dets3d.boxes2d must be ({n}, 4), got {b2.shape}"
                )
            given = ~np.isnan(b2).all(axis=1)
            broken = given & (
                ~np.isfinite(b2).all(axis=1) | (b2[:, 2] <= b2[:, 0]) | (b2[:, 3] <= b2[:, 1])
            )
            for row in np.nonzero(broken)[0]:
                self._bad(
                    f"frame {frame}: 3D detection row {row} boxes2d {b2[row].tolist()} "
                    "(need finite x1 < x2, y1 < y2); its 2D box is ignored",
                    "dropped_boxes2d",
                )
                b2[row] = np.nan
        f2 = self._check_feat2d(d.features2d, n, frame, "dets3d.features2d")
        out = Detections3D(boxes, scores, b2, feats, f2)
        keep &= scores >= self.cfg.lifecycle.min_det_score
        return out if keep.all() else out.select(keep)

    def _check_feat2d(
        self, f: np.ndarray | None, n: int, frame: int, what: str
    ) -> FloatArray | None:
        """(n, F2) float64 2D features with the length of earlier frames, else TrackerInputError."""
        if f is None:
            return None
        arr = np.asarray(f, dtype=np.float64)
        if arr.ndim != 2 or len(arr) != n:
            raise TrackerInputError(f"frame {frame}: {what} must be (N={n}, F2), got {arr.shape}")
        if n and self._feat2d_dim is None:
            self._feat2d_dim = arr.shape[1]
        if n and arr.shape[1] != self._feat2d_dim:
            raise TrackerInputError(
                f"frame {frame}: {what} has length {arr.shape[1]}, earlier frames had "
                f"{self._feat2d_dim}"
            )
        return arr

    def _clean2d(self, d: Detections2D, frame: int) -> Detections2D:
        boxes = np.asarray(d.boxes, dtype=np.float64)
        if boxes.size == 0:
            boxes = boxes.reshape(0, 4)
        if boxes.ndim != 2 or boxes.shape[1] != 4:
            raise TrackerInputError(
                f"frame {frame}: dets2d.boxes must be (M, 4) [x1, y1, x2, y2], got {boxes.shape}"
            )
        scores = np.asarray(d.scores, dtype=np.float64).reshape(-1)
        if len(scores) != len(boxes):
            raise TrackerInputError(
                f"frame {frame}: dets2d.scores has {len(scores)} rows, boxes {len(boxes)}"
            )
        bad = ~np.isfinite(boxes).all(axis=1) | ~np.isfinite(scores)
        bad |= (boxes[:, 2] <= boxes[:, 0]) | (boxes[:, 3] <= boxes[:, 1])
        f2 = self._check_feat2d(d.features, len(boxes), frame, "dets2d.features")
        if f2 is not None:
            bad |= ~np.isfinite(f2).all(axis=1)
        for row in np.nonzero(bad)[0]:
            self._bad(
                f"frame {frame}: 2D detection row {row} box {boxes[row].tolist()} score "
                f"{scores[row]} ({', '.join(BOX2D_FIELDS)} finite, x1 < x2, y1 < y2, "
                "finite feature)",
                "skipped_rows_2d",
            )
        out = Detections2D(boxes, scores, f2)
        return out.select(~bad) if bad.any() else out

    # ------------------------------------------------------------------ the frame
    def step(self, frame: FrameInput) -> TrackSet:
        """Advance to ``frame`` (strictly after the previous one) and return its reported tracks."""
        f = int(frame.frame)
        if self._last_frame is not None and f <= self._last_frame:
            raise TrackerInputError(
                f"frame {f} given after frame {self._last_frame}: frames must strictly increase"
            )
        d3 = self._clean3d(frame.dets3d, f)
        d2 = self._clean2d(frame.dets2d, f)
        steps = 1 if self._last_frame is None else f - self._last_frame
        self._last_frame = f
        self.stats.frames += 1
        self._predict(steps)

        tr = self._tracks
        T, M = len(tr.x), len(d3)
        tr.matched = np.zeros(T, dtype=bool)
        tr.box2d = np.full((T, 4), np.nan)
        tr.box3d = np.full((T, 7), np.nan)
        gate3 = np.zeros((T, M), dtype=bool)
        if T and M:
            gate3 = self._round_3d(d3)
        if (
            self.cfg.association.second_round_2d
            and self.box_model is not None
            and len(d2)
            and not tr.matched.all()
            and T
        ):
            self._round_2d(d2)

        st, hits, misses = self.lifecycle.advance(tr.state, tr.hits, tr.misses, tr.matched)
        tr.state, tr.hits, tr.misses = st, hits, misses
        alive = st != DELETED
        if not alive.all():
            self._tracks = tr.select(alive)
        if M:
            born = birth_mask(gate3, d3.scores, self.cfg.lifecycle.birth_min_score)
            if born.any():
                self._birth(d3.select(born))
        return self._output(f)

    def _predict(self, steps: int) -> None:
        tr = self._tracks
        if not len(tr.x):
            return
        F = kalman.transition(self.cfg.kalman.frame_period_s * steps)
        tr.x, tr.P = kalman.predict(tr.x, tr.P, F, kalman.process_noise(self.cfg.kalman, steps))

    # ------------------------------------------------------------------ round 1: 3D
    def _jpda(
        self,
        rows: np.ndarray,
        cols: np.ndarray,
        pair_cost: FloatArray,
        gate: np.ndarray,
        clusters: Clusters,
    ) -> tuple[FloatArray, FloatArray]:
        """JPDA marginals of a (rows x detections) gate whose gated pairs (rows[e], cols[e]) cost
        ``pair_cost[e]``; shared by the 3D round and the 2D-only round."""
        ac = self.cfg.association
        costs = np.zeros(gate.shape)
        costs[rows, cols] = pair_cost
        return jpda_marginals(
            costs,
            gate,
            np.full(gate.shape[0], self._miss),
            ac.m_best,
            method=ac.method,
            exact_max_tracks=ac.exact_max_tracks,
            exact_max_events=ac.exact_max_events,
            clusters=clusters,
        )

    def _round_3d(self, d3: Detections3D) -> np.ndarray:
        tr, ac = self._tracks, self.cfg.association
        T, M = len(tr.x), len(d3)
        S = tr.P[:, :7, :7] + self._R3
        s_inv = np.linalg.inv(S)
        ti, dj = candidate_pairs(
            tr.x[:, :3], d3.boxes[:, :3], np.trace(S, axis1=1, axis2=2), self._gate3
        )
        nu = kalman.innovation_3d(d3.boxes[dj], tr.x[ti], self.cfg.kalman.heading_flip)
        maha = mahalanobis_sq(nu, s_inv, ti)
        ok = maha <= self._gate3
        ti, dj, nu, maha = ti[ok], dj[ok], nu[ok], maha[ok]
        gate = np.zeros((T, M), dtype=bool)
        gate[ti, dj] = True
        if not len(ti):
            return gate
        clusters = gate_clusters(gate)
        if len(clusters.multi):
            self.stats.multi_track_clusters += len(clusters.multi)
            big = int(np.bincount(clusters.track_label).max())
            self.stats.largest_cluster = max(self.stats.largest_cluster, big)
        extra = self._pair + 0.5 * ac.mahalanobis_weight * maha

        def marginals(pair_cost: FloatArray) -> tuple[FloatArray, FloatArray]:
            return self._jpda(ti, dj, pair_cost + extra, gate, clusters)

        app_ok = (
            ac.use_appearance
            and ac.cost != "iou"
            and d3.features is not None
            and tr.feat is not None
        )
        if app_ok:
            assert tr.feat is not None and d3.features is not None
            app = appearance_cost(tr.feat[ti], d3.features[dj]) / ac.appearance_temperature
            beta, beta0 = _choose_cost(
                ac.cost,
                app,
                lambda: iou3d_cost(tr.x[ti, :7], d3.boxes[dj]) / ac.iou_temperature,
                marginals,
                clusters,
                ti,
            )
        else:
            beta, beta0 = marginals(iou3d_cost(tr.x[ti, :7], d3.boxes[dj]) / ac.iou_temperature)

        self._update_3d(ti, dj, nu, beta, beta0, s_inv)
        if ac.update_2d and self.box_model is not None and d3.boxes2d is not None:
            self._update_2d(ti, dj, d3.boxes2d, beta)
        mt, md = hungarian_matches(beta, ac.p_assn, clusters)
        tr.matched[mt] = True
        tr.score_sum[mt] += d3.scores[md]
        tr.box3d[mt] = d3.boxes[md]
        hit_p = self.cfg.lifecycle.hit_min_prob
        if hit_p is not None:
            extra_hit = (1.0 - beta0 >= hit_p) & ~tr.matched
            if extra_hit.any():
                w = beta[extra_hit]
                tr.score_sum[extra_hit] += (w @ d3.scores) / w.sum(axis=1)
                tr.matched[extra_hit] = True
        if d3.boxes2d is not None:
            tr.box2d[mt] = d3.boxes2d[md]
        if app_ok:
            assert tr.feat is not None and d3.features is not None
            m = ac.appearance_momentum
            old = tr.feat[mt]
            new = d3.features[md]
            tr.feat[mt] = np.where(np.isfinite(old), m * old + (1.0 - m) * new, new)
        elif d3.features is not None and tr.feat is not None:
            tr.feat[mt] = d3.features[md]
        if d3.features2d is not None:
            if tr.feat2d is None:
                tr.feat2d = np.full((len(tr.x), d3.features2d.shape[1]), np.nan)
            tr.feat2d[mt] = d3.features2d[md]
        return gate

    def _update_3d(self, ti, dj, nu, beta, beta0, s_inv) -> None:
        tr = self._tracks
        rows, local = _rows_of(ti, len(tr.x))
        x, P = kalman.pda_update(
            tr.x[rows],
            tr.P[rows],
            None,
            self._R3,
            nu,
            local,
            beta[ti, dj],
            beta0[rows],
            s_inv[rows],
        )
        x[:, 3:6] = np.maximum(x[:, 3:6], MIN_SIZE)
        tr.x[rows], tr.P[rows] = x, P

    def _update_2d(self, ti, dj, boxes2d: FloatArray, beta: FloatArray) -> None:
        """Dual update: PDA EKF with the 2D boxes of the same detections and marginals."""
        tr, model = self._tracks, self.box_model
        assert model is not None
        has = ~np.isnan(boxes2d[dj]).any(axis=1)
        ti, dj = ti[has], dj[has]
        if not len(ti):
            return
        rows, local = _rows_of(ti, len(tr.x))
        hull, ok, J = model.hull_and_jacobian(tr.x[rows, :7])
        if self.cfg.association.skip_2d_update_if_truncated:
            ok &= model.inside_image(hull)
        if not ok.all():
            keep = ok[local]
            ti, dj, local = ti[keep], dj[keep], local[keep]
            if not len(ti):
                return
            rows, local = _rows_of(ti, len(tr.x))
            hull, J = hull[ok], J[ok]
        b = beta[ti, dj]
        b0 = 1.0 - np.bincount(local, b, len(rows))
        nu = model.residual(boxes2d[dj], hull[local])
        x, P = kalman.pda_update(
            tr.x[rows], tr.P[rows], J, self._R2, nu, local, b, np.clip(b0, 0, 1)
        )
        x[:, 3:6] = np.maximum(x[:, 3:6], MIN_SIZE)
        tr.x[rows], tr.P[rows] = x, P

    # ------------------------------------------------------------------ round 2: 2D only
    def _round_2d(self, d2: Detections2D) -> None:
        tr, ac, model = self._tracks, self.cfg.association, self.box_model
        assert model is not None
        cand = np.nonzero(~tr.matched)[0]
        hull, ok, J = model.hull_and_jacobian(tr.x[cand, :7])
        cand, hull, J = cand[ok], hull[ok], J[ok]
        if not len(cand):
            return
        S = J @ tr.P[cand] @ J.transpose(0, 2, 1) + self._R2
        s_inv = np.linalg.inv(S)
        U, M = len(cand), len(d2)
        li, dj = np.divmod(np.arange(U * M), M)
        nu = model.residual(d2.boxes[dj], hull[li])
        d2m = mahalanobis_sq(nu, s_inv, li)
        okp = d2m <= self._gate2
        li, dj, nu = li[okp], dj[okp], nu[okp]
        if not len(li):
            return
        gate = np.zeros((U, M), dtype=bool)
        gate[li, dj] = True
        clusters = gate_clusters(gate)

        def marginals(pair_cost: FloatArray) -> tuple[FloatArray, FloatArray]:
            return self._jpda(li, dj, pair_cost + self._pair, gate, clusters)

        def iou_cost() -> FloatArray:
            return iou2d_cost(hull[li], d2.boxes[dj]) / ac.iou2d_temperature

        f2 = tr.feat2d
        if ac.use_appearance and ac.cost != "iou" and d2.features is not None and f2 is not None:
            app = appearance_cost(f2[cand[li]], d2.features[dj]) / ac.appearance_temperature
            beta, beta0 = _choose_cost(ac.cost, app, iou_cost, marginals, clusters, li)
        else:
            beta, beta0 = marginals(iou_cost())
        rows, local = _rows_of(li, U)
        x, P = kalman.pda_update(
            tr.x[cand[rows]],
            tr.P[cand[rows]],
            J[rows],
            self._R2,
            nu,
            local,
            beta[li, dj],
            beta0[rows],
        )
        x[:, 3:6] = np.maximum(x[:, 3:6], MIN_SIZE)
        tr.x[cand[rows]], tr.P[cand[rows]] = x, P
        mt, md = hungarian_matches(beta, ac.p_assn, clusters)
        if ac.count_2d_only_as_hit:
            tr.matched[cand[mt]] = True
            tr.score_sum[cand[mt]] += d2.scores[md]
        tr.box2d[cand[mt]] = d2.boxes[md]
        if d2.features is not None:
            if tr.feat2d is None:
                tr.feat2d = np.full((len(tr.x), d2.features.shape[1]), np.nan)
            tr.feat2d[cand[mt]] = d2.features[md]

    # ------------------------------------------------------------------ births and output
    def _birth(self, d: Detections3D) -> None:
        n = len(d)
        x, P = kalman.initial_state(d.boxes, self.cfg.kalman)
        state, hits, misses = self.lifecycle.born(n)
        ids = np.arange(self._next_id, self._next_id + n, dtype=np.int64)
        self._next_id += n
        feat = None if d.features is None else np.asarray(d.features, dtype=np.float64).copy()
        b2 = np.full((n, 4), np.nan) if d.boxes2d is None else d.boxes2d.copy()
        f2 = None if d.features2d is None else np.asarray(d.features2d, dtype=np.float64).copy()
        new = _Tracks(
            x,
            P,
            ids,
            state,
            hits,
            misses,
            d.scores.copy(),
            feat,
            f2,
            b2,
            d.boxes.copy(),
            np.ones(n, bool),
        )
        self._tracks = self._tracks.append(new)
        self.stats.births += n

    def _output(self, frame: int) -> TrackSet:
        tr, oc = self._tracks, self.cfg.output
        keep = np.ones(len(tr.x), dtype=bool)
        if oc.confirmed_only:
            keep &= tr.state == CONFIRMED
        keep &= tr.misses <= oc.max_misses
        mean_score = tr.score_sum / np.maximum(tr.hits, 1)
        keep &= mean_score >= oc.min_mean_score
        x = tr.x[keep]
        k = len(x)
        boxes2d = np.full((k, 4), np.nan)
        if self.box_model is not None and k:
            need: np.ndarray = np.ones(k, dtype=bool)
            if oc.box2d == "detection":
                det2d = tr.box2d[keep]
                has = ~np.isnan(det2d[:, 0])
                boxes2d[has] = det2d[has]
                need = np.logical_not(has)
            if need.any():
                hull, ok = self.box_model.project(x[need, :7])
                inner = getattr(self.box_model, "inner", self.box_model)
                if not isinstance(inner, CylindricalBoxModel):
                    hull[:, [0, 2]] = np.clip(hull[:, [0, 2]], 0, self.box_model.width - 1)
                    hull[:, [1, 3]] = np.clip(hull[:, [1, 3]], 0, self.box_model.height - 1)
                hull[~ok] = np.nan
                boxes2d[need] = hull
        boxes = x[:, :7]
        if oc.box3d == "detection":
            det3d = tr.box3d[keep]
            has3 = ~np.isnan(det3d[:, 0])
            boxes[has3] = det3d[has3]
        return TrackSet(
            frame=frame,
            ids=tr.ids[keep],
            boxes=boxes,
            velocities=x[:, 7:9],
            boxes2d=boxes2d,
            scores=mean_score[keep],
            confirmed=tr.state[keep] == CONFIRMED,
            hits=tr.hits[keep],
            updated=tr.matched[keep],
        )

    @property
    def num_tracks(self) -> int:
        return len(self._tracks.x)
