"""The KITTI 2D variant: JPDA tracking of image boxes alone, state (x, y, w, h, vx, vy) in pixels.

(x, y) is the box centre, (w, h) its size, (vx, vy) the centre's velocity in pixels per second;
constant velocity. The association (``tracking.association``: 2D Mahalanobis gate, clusters,
2D IoU / appearance cost, JPDA marginals, Hungarian match with p_assn), the PDA update and the
state machine are those of the 3D tracker. Input: ``FrameInput.dets2d`` (a frame's ``dets3d`` is
ignored). Config keys only the 3D tracker uses (``UNHONOURED_KEYS``) must stay at their defaults.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from tracking.association import (
    Association,
    AssociationParams,
    CostChoice,
    MeasurementPrediction,
    associate,
)
from tracking.config import TrackerConfig, reject_unhonoured
from tracking.costs import appearance_cost, iou2d_cost
from tracking.geometry.boxes import BOX2D_FIELDS
from tracking.geometry.transforms import FloatArray
from tracking.kalman import pda_update
from tracking.lifecycle import (
    CONFIRMED,
    DELETED,
    FrameClock,
    FrameTime,
    Lifecycle,
    TrackTable,
    birth_mask,
    column,
    optional_column,
)
from tracking.tracker import TrackerStats
from tracking.types import Detections2D, FrameInput, TrackerInputError, TrackSet

log = logging.getLogger(__name__)

H2D = np.eye(4, 6)
MIN_SIZE_PX = 1.0  # a PDA update must not shrink a box below one pixel

# TrackerConfig keys of the 3D tracker that this variant has no counterpart for (its noise is
# ``Pixel2DNoise``; there is no 3D box, hull, second round or per-cluster entropy choice).
# ``association.cost`` 'entropy' (the default) here means the appearance cost where features
# are given, as 'appearance' does; 'sum' adds the IoU and appearance costs, as in the 3D tracker.
UNHONOURED_KEYS = (
    "kalman.init_std",
    "kalman.process_std",
    "kalman.meas_std_3d",
    "kalman.meas_std_2d_px",
    "kalman.hull_scale_2d",
    "kalman.heading_flip",
    "association.iou_temperature",
    "association.appearance_momentum",
    "association.update_2d",
    "association.skip_2d_update_if_truncated",
    "association.second_round_2d",
    "association.count_2d_only_as_hit",
    "lifecycle.hit_min_prob",
    "lifecycle.min_det_score",
    "lifecycle.min_det_score_2d",
    "lifecycle.reid_window_s",
    "lifecycle.merge_within_m",
    "output.box2d",
    "output.box3d",
    "ground.z_m",
    "centroid.radial_offset_m",
)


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


@dataclass
class _Tracks2D(TrackTable):
    """The live pixel tracks as aligned arrays (T rows)."""

    x: FloatArray = column(6)  # (T, 6) [cx, cy, w, h, vx, vy] pixels, pixels/s
    P: FloatArray = column(6, 6)  # (T, 6, 6)
    ids: np.ndarray = column(dtype=np.int64)  # (T,)
    state: np.ndarray = column(dtype=np.int64)  # (T,) lifecycle state
    hits: np.ndarray = column(dtype=np.int64)  # (T,)
    misses: np.ndarray = column(dtype=np.int64)  # (T,) consecutive
    score_sum: FloatArray = column()  # (T,) sum of matched detection scores
    feat: FloatArray | None = optional_column()  # (T, F) appearance, NaN rows unknown


class Tracker2D:
    """Online 2D JPDA tracker for one sequence (``step(FrameInput) -> TrackSet``, boxes2d only).

    Raises ``ConfigError`` for a config that sets any of ``UNHONOURED_KEYS``.
    """

    def __init__(self, config: TrackerConfig, noise: Pixel2DNoise | None = None) -> None:
        reject_unhonoured(config, UNHONOURED_KEYS, "Tracker2D (the KITTI 2D variant)")
        self.cfg = config
        self.noise = noise or Pixel2DNoise()
        self._R = np.diag(np.square(self.noise.measurement))
        self._params = AssociationParams.from_config(config.association)
        lc = config.lifecycle
        self.lifecycle = Lifecycle(lc.n_init, lc.n_term, lc.tentative_n_term)
        self.clock = FrameClock(config.kalman.frame_period_s, lc.max_gap_s)
        self.reset()

    def reset(self) -> None:
        self._tracks = _Tracks2D.empty()
        self._next_id = 1
        self._last: int | None = None
        self._feat_dim: int | None = None
        self.clock.reset()
        self.stats = TrackerStats()

    @property
    def num_tracks(self) -> int:
        return len(self._tracks)

    def step(self, frame: FrameInput) -> TrackSet:
        """Advance to ``frame`` (strictly after the previous one) and return its reported tracks."""
        f = int(frame.frame)
        if self._last is not None and f <= self._last:
            raise TrackerInputError(
                f"frame {f} given after frame {self._last}: frames must increase"
            )
        d = self._clean(frame.dets2d, f)
        when = self.clock.advance(f, frame.timestamp, self._bad_timestamp)
        self._last = f
        self.stats.frames += 1
        z = xyxy_to_cxcywh(d.boxes)
        if when.gap:
            self.stats.gaps += 1
            self.stats.ended_by_gap += len(self._tracks)
            self._tracks = _Tracks2D.empty()  # see lifecycle.max_gap_s; ids are never reused
        self._predict(when)
        tr = self._tracks
        matched = np.zeros(len(tr), dtype=bool)
        gate = np.zeros((len(tr), len(d)), dtype=bool)
        if len(tr) and len(d):
            assoc = associate(self._prediction(), z, self._cost(d), self._params)
            gate = assoc.gate
            self.stats.huge_clusters += assoc.huge_clusters
            if assoc.n_pairs:
                self._update(assoc)
                self._record(assoc, d, matched)
        tr.state, tr.hits, tr.misses = self.lifecycle.advance(tr.state, tr.hits, tr.misses, matched)
        self._tracks = tr.select(tr.state != DELETED)
        if len(d):
            born = birth_mask(gate, d.scores, self.cfg.lifecycle.birth_min_score)
            if born.any():
                self._birth(z[born], d.select(born))
        return self._output(f)

    # ------------------------------------------------------------------ input
    def _bad_timestamp(self, msg: str) -> None:
        if self.cfg.on_bad_detection == "raise":
            raise TrackerInputError(msg)
        self.stats.bad_timestamps += 1
        log.warning("timed by the frame rate: %s", msg)

    def _clean(self, d: Detections2D, frame: int) -> Detections2D:
        """Finite boxes with x1 < x2, y1 < y2; other rows skipped (counted, logged) or raised
        per ``on_bad_detection``."""
        boxes = np.asarray(d.boxes, dtype=np.float64)
        if boxes.size == 0:
            boxes = boxes.reshape(0, 4)
        if boxes.ndim != 2 or boxes.shape[1] != 4:
            raise TrackerInputError(
                f"frame {frame}: dets2d.boxes must be (M, 4) [x1, y1, x2, y2], got {boxes.shape}"
            )
        m = len(boxes)
        scores = np.asarray(d.scores, dtype=np.float64).reshape(-1)
        if len(scores) != m:
            raise TrackerInputError(
                f"frame {frame}: dets2d.scores has {len(scores)} rows, boxes {m}"
            )
        feats = None if d.features is None else np.asarray(d.features, dtype=np.float64)
        if feats is not None:
            if feats.ndim != 2 or len(feats) != m:
                raise TrackerInputError(
                    f"frame {frame}: dets2d.features must be (M={m}, F), got {feats.shape}"
                )
            if m and self._feat_dim is None:
                self._feat_dim = feats.shape[1]
            if m and feats.shape[1] != self._feat_dim:
                raise TrackerInputError(
                    f"frame {frame}: dets2d.features has length {feats.shape[1]}, earlier "
                    f"frames had {self._feat_dim}"
                )
        ok = np.isfinite(boxes).all(1) & (boxes[:, 2] > boxes[:, 0]) & (boxes[:, 3] > boxes[:, 1])
        ok &= np.isfinite(scores)  # a -inf score would make the track's mean score -inf
        for row in np.nonzero(~ok)[0]:
            msg = (
                f"frame {frame}: 2D detection row {row} box {boxes[row].tolist()} score "
                f"{scores[row]} ({', '.join(BOX2D_FIELDS)} finite, x1 < x2, y1 < y2, finite score)"
            )
            if self.cfg.on_bad_detection == "raise":
                raise TrackerInputError(msg)
            self.stats.skipped_rows_2d += 1
            log.warning("skipped: %s", msg)
        out = Detections2D(boxes, scores, feats)
        return out if ok.all() else out.select(ok)

    # ------------------------------------------------------------------ predict, associate, update
    def _predict(self, when: FrameTime) -> None:
        tr = self._tracks
        F = np.eye(6)
        F[0, 4] = F[1, 5] = when.dt_s
        Q = np.diag(np.square(self.noise.process)) * when.periods
        tr.x = tr.x @ F.T
        tr.P = F @ tr.P @ F.T + Q

    def _prediction(self) -> MeasurementPrediction:
        tr = self._tracks
        return MeasurementPrediction(
            mean=tr.x[:, :4],
            s_inv=np.linalg.inv(tr.P[:, :4, :4] + self._R),
            residual=lambda z, h: z - h,
        )

    def _cost(self, d: Detections2D) -> CostChoice:
        ac, tr = self.cfg.association, self._tracks
        boxes, feats, feat = d.boxes, d.features, tr.feat

        def iou(ti: np.ndarray, dj: np.ndarray) -> FloatArray:
            return iou2d_cost(cxcywh_to_xyxy(tr.x[ti, :4]), boxes[dj]) / ac.iou2d_temperature

        if not ac.use_appearance or ac.cost == "iou" or feats is None or feat is None:
            return CostChoice(iou)

        def app(ti: np.ndarray, dj: np.ndarray) -> FloatArray:
            return appearance_cost(feat[ti], feats[dj]) / ac.appearance_temperature

        return CostChoice(iou, app, "sum" if ac.cost == "sum" else "appearance")

    def _update(self, assoc: Association) -> None:
        tr, rows = self._tracks, assoc.rows
        H = np.broadcast_to(H2D, (len(rows), 4, 6))
        tr.x[rows], tr.P[rows] = pda_update(
            tr.x[rows],
            tr.P[rows],
            H,
            self._R,
            assoc.innovation,
            assoc.local,
            assoc.pair_beta,
            assoc.beta0[rows],
        )
        tr.x[:, 2:4] = np.maximum(tr.x[:, 2:4], MIN_SIZE_PX)

    def _record(self, assoc: Association, d: Detections2D, matched: np.ndarray) -> None:
        """Hungarian matches: hits, scores, appearance replaced by the matched detection's."""
        tr = self._tracks
        mt, md = assoc.matches(self.cfg.association.p_assn)
        matched[mt] = True
        tr.score_sum[mt] += d.scores[md]
        if tr.feat is not None and d.features is not None:
            tr.feat[mt] = d.features[md]

    # ------------------------------------------------------------------ births and output
    def _birth(self, z: FloatArray, d: Detections2D) -> None:
        """New tentative tracks at the (n, 4) [cx, cy, w, h] boxes ``z`` of detections ``d``."""
        n = len(z)
        x = np.zeros((n, 6))
        x[:, :4] = z
        state, hits, misses = self.lifecycle.born(n)
        new = _Tracks2D(
            x=x,
            P=np.broadcast_to(np.diag(np.square(self.noise.init)), (n, 6, 6)).copy(),
            ids=np.arange(self._next_id, self._next_id + n, dtype=np.int64),
            state=state,
            hits=hits,
            misses=misses,
            score_sum=d.scores.copy(),
            feat=None if d.features is None else d.features.copy(),
        )
        self._next_id += n
        self._tracks = self._tracks.append(new)

    def _output(self, frame: int) -> TrackSet:
        tr, oc = self._tracks, self.cfg.output
        keep = tr.misses <= oc.max_misses
        if oc.confirmed_only:
            keep &= tr.state == CONFIRMED
        mean = tr.score_sum / np.maximum(tr.hits, 1)
        keep &= mean >= oc.min_mean_score
        k = int(keep.sum())
        return TrackSet(
            frame=frame,
            ids=tr.ids[keep].copy(),
            boxes=np.full((k, 7), np.nan),
            velocities=tr.x[keep, 4:6].copy(),
            boxes2d=cxcywh_to_xyxy(tr.x[keep, :4]),
            scores=mean[keep],
            confirmed=tr.state[keep] == CONFIRMED,
            hits=tr.hits[keep].copy(),
            updated=tr.misses[keep] == 0,
        )
