"""The JRMOT tracking block: ``Tracker.step(FrameInput) -> TrackSet``.

Per frame: predict every track (constant velocity) over the time since the previous frame
(``FrameInput.timestamp``, else ``kalman.frame_period_s`` x the frame index difference; a gap
beyond ``lifecycle.max_gap_s`` ends every track first: ``tracking.lifecycle.FrameClock``); round 1
associates tracks with 3D detections (Mahalanobis gate, clusters, appearance or 3D IoU cost chosen
per cluster by lower entropy, JPDA marginals) and runs the dual PDA update (3D box, then the 2D box
through the camera model); round 2 associates the tracks left unmatched with 2D-only detections (2D
IoU, PDA EKF update); then the state machine in ``tracking.lifecycle`` runs, detections outside
every gate start tentative tracks, and the output rule picks the tracks to report. Each round
builds one ``tracking.association.Association`` (gate, clusters, pairs, innovations, marginals) and
the PDA updates and match bookkeeping read from it. ``association.mahalanobis_weight`` acts on
round 1.

One instance tracks one sequence; track ids come from its own counter.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from tracking import kalman
from tracking.association import (
    Association,
    AssociationParams,
    CostChoice,
    MeasurementPrediction,
    associate,
    distinct_rows,
)
from tracking.box_models import BoxModel, ScaledHullModel
from tracking.centroid import move_to_centroid
from tracking.coincident import coincident
from tracking.config import ConfigError, TrackerConfig
from tracking.costs import appearance_cost, iou2d_cost, iou3d_cost
from tracking.geometry.boxes import BOX2D_FIELDS, BOX3D_FIELDS
from tracking.geometry.transforms import FloatArray
from tracking.ground import stand_on_ground
from tracking.lifecycle import (
    CONFIRMED,
    DELETED,
    TENTATIVE,
    FrameClock,
    FrameTime,
    Lifecycle,
    TrackTable,
    birth_mask,
    column,
    optional_column,
)
from tracking.lost_tracks import LostTracks, max_feature_distance2
from tracking.scores import (
    MIN_DETECTIONS_TO_CHECK,
    MIN_DETECTIONS_TO_CHECK_RANGE,
    ScoreCalibration,
)
from tracking.types import Detections2D, Detections3D, FrameInput, TrackerInputError, TrackSet

log = logging.getLogger(__name__)

MIN_SIZE = 0.05  # metres; a PDA update must not shrink a box to zero or below


@dataclass
class _Tracks(TrackTable):
    """The tracker's live tracks as aligned arrays (T rows)."""

    x: FloatArray = column(9)  # (T, 9) state
    P: FloatArray = column(9, 9)  # (T, 9, 9)
    ids: np.ndarray = column(dtype=np.int64)  # (T,)
    state: np.ndarray = column(dtype=np.int64)  # (T,) lifecycle state
    hits: np.ndarray = column(dtype=np.int64)  # (T,)
    misses: np.ndarray = column(dtype=np.int64)  # (T,) consecutive
    score_sum: FloatArray = column()  # (T,) sum of matched detection scores
    feat: FloatArray | None = optional_column()  # (T, F) appearance, NaN rows unknown
    feat2d: FloatArray | None = optional_column()  # (T, F2) 2D appearance (2D-only detections)
    box2d: FloatArray = column(4)  # (T, 4) 2D box of this frame's matched detection, NaN if none
    box3d: FloatArray = column(7)  # (T, 7) 3D box of this frame's matched detection, NaN if none
    matched: np.ndarray = column(dtype=bool)  # (T,) matched in the current frame
    hit_xy: FloatArray = column(2)  # (T, 2) ground position (m) after the last match
    hit_t: FloatArray = column()  # (T,) tracker clock (s) of the last match


@dataclass
class TrackerStats:
    """Counters of what the tracker skipped or did (for logs and benchmarks)."""

    frames: int = 0
    rows_3d: int = 0  # well-formed 3D detection rows given
    below_min_det_score: int = 0  # ... of those, dropped on input under lifecycle.min_det_score
    births_below_score: int = 0  # 3D detections outside every gate under birth_min_score
    # 1: the raw 3D scores did not look like config.scores' detector (calibrate_scores; logged)
    scores_off_scale: int = 0
    skipped_rows_3d: int = 0
    skipped_rows_2d: int = 0
    dropped_boxes2d: int = 0
    multi_track_clusters: int = 0  # clusters of two or more tracks (round 1)
    largest_cluster: int = 0  # most tracks in one round-1 cluster
    births: int = 0
    bad_timestamps: int = 0  # frames whose timestamp was unusable (timed by the fixed rate)
    gaps: int = 0  # frames after a gap longer than lifecycle.max_gap_s (every track ended)
    ended_by_gap: int = 0  # tracks those gaps ended
    huge_clusters: int = 0  # clusters over association.huge_cluster_tracks (few joint events)
    thin_boxes_to_2d: int = 0  # 3D detections under lifecycle.min_box_points made 2D-only
    thin_boxes_dropped: int = 0  # ... of those, the ones without a 2D box (dropped)
    reidentified: int = 0  # new tracks that took an ended track's id (lifecycle.reid_window_s)
    duplicates_deleted: int = 0  # confirmed tracks on an older one's person (merge_within_m)
    # ground.z_m: 3D detections whose height came from their column's top point, those that
    # kept their own (empty column or a height out of range), and rows left as they were
    # because their frame carried no top_z
    ground_top_heights: int = 0
    ground_own_heights: int = 0
    ground_rows_without_top_z: int = 0
    # centroid.radial_offset_m: 3D detections moved onto their points' shifted centroid, those
    # kept because their box held no point, and rows left as they were because their frame
    # carried no centroid
    centroid_moved: int = 0
    centroid_empty_boxes: int = 0
    centroid_rows_without_centroid: int = 0


class Tracker:
    """Online JRMOT tracker for one sequence.

    ``box_model`` maps ground-frame 3D boxes to image boxes (``PinholeBoxModel`` for KITTI,
    ``CylindricalBoxModel`` for JRDB); without one the 2D update and the 2D-only round are off.
    """

    def __init__(
        self,
        config: TrackerConfig,
        box_model: BoxModel | None = None,
        *,
        calibrate_scores: bool = False,
    ) -> None:
        """``calibrate_scores``: map each 3D detection score through ``config.scores`` on input
        (``tracking.scores``; a no-op for a preset without quantiles), as the JRDB builders do.
        Off by default: the KITTI runner maps its scores itself, with a check per sequence."""
        self.cfg = config
        self._calibration = (
            ScoreCalibration.from_config(config.scores, "the preset's scores table")
            if calibrate_scores
            else None
        )
        kc = config.kalman
        su, sv = (float(v) for v in kc.hull_scale_2d)
        if box_model is not None and (su, sv) != (1.0, 1.0):
            box_model = ScaledHullModel(box_model, su, sv)
        self.box_model = box_model
        self._R3 = np.diag(np.square(kc.meas_std_3d))
        self._R2 = np.eye(4) * kc.meas_std_2d_px**2
        ac = config.association
        self._params3 = AssociationParams.from_config(ac)
        self._params2 = AssociationParams.from_config(ac, mahalanobis_weight=False)
        self.lifecycle = Lifecycle(
            config.lifecycle.n_init, config.lifecycle.n_term, config.lifecycle.tentative_n_term
        )
        self.clock = FrameClock(kc.frame_period_s, config.lifecycle.max_gap_s)
        self._reid_max_d2 = self._reid_threshold(config)
        self.reset()

    @staticmethod
    def _reid_threshold(cfg: TrackerConfig) -> float | None:
        """The squared feature distance re-identification accepts; None: re-identification off
        (``lifecycle.reid_window_s`` None, or a tracker that uses no appearance)."""
        lc, ac = cfg.lifecycle, cfg.association
        if lc.reid_window_s is None or not ac.use_appearance or ac.cost == "iou":
            return None
        if ac.cost != "sum":
            raise ConfigError(
                f"lifecycle.reid_window_s={lc.reid_window_s} needs association.cost 'sum' (its "
                f"appearance fit gives the log-likelihood ratio), got {ac.cost!r}"
            )
        return max_feature_distance2(
            ac.appearance_offset, ac.appearance_temperature, lc.reid_min_llr
        )

    def reset(self) -> None:
        self._tracks = _Tracks.empty()
        self._next_id = 1
        self._last_frame: int | None = None
        self._feat_dim: int | None = None
        self._feat2d_dim: int | None = None
        self.clock.reset()
        self._lost = LostTracks()
        self.stats = TrackerStats()
        # raw 3D scores until the scale check has enough of them (None: checked)
        self._raw_scores: list[np.ndarray] | None = []

    # ------------------------------------------------------------------ input checks
    def _bad(self, msg: str, kind: str) -> None:
        if self.cfg.on_bad_detection == "raise":
            raise TrackerInputError(msg)
        setattr(self.stats, kind, getattr(self.stats, kind) + 1)
        log.warning("skipped: %s", msg)

    def _clean3d(self, d: Detections3D, frame: int) -> Detections3D:
        """Checked (N, ...) float64 arrays; bad rows skipped (or raised), broken 2D boxes NaN,
        rows below ``min_det_score`` dropped."""
        boxes, scores = self._check_boxes3d(d, frame)
        n = len(boxes)
        keep = self._valid_rows3d(boxes, scores, frame)
        if self._calibration is not None:
            scores = self._calibrate(scores, keep, frame)
        feats = self._check_feat3d(d.features, n, frame, keep)
        b2 = self._check_boxes2d_of_3d(d.boxes2d, n, frame)
        f2 = self._check_feat2d(d.features2d, n, frame, "dets3d.features2d")
        pts = self._check_points(d.points, n, frame)
        top = self._check_box_measure(d.top_z, n, 1, "top_z", frame)
        cen = self._check_box_measure(d.centroid, n, 2, "centroid", frame)
        out = Detections3D(boxes, scores, b2, feats, f2, pts, top, cen)
        self.stats.rows_3d += int(keep.sum())
        low = keep & (scores < self.cfg.lifecycle.min_det_score)
        self.stats.below_min_det_score += int(low.sum())
        keep &= ~low
        out = out if keep.all() else out.select(keep)
        cc, gc = self.cfg.centroid, self.cfg.ground
        if cc.radial_offset_m is not None:
            out = self._refine_boxes(
                out, "centroid", "centroid.radial_offset_m",
                lambda b, c: move_to_centroid(b, c, cc),
                ("centroid_moved", "centroid_empty_boxes", "centroid_rows_without_centroid"),
            )  # fmt: skip
        if gc.z_m is not None:
            out = self._refine_boxes(
                out, "top_z", "ground.z_m", lambda b, t: stand_on_ground(b, t, gc),
                ("ground_top_heights", "ground_own_heights", "ground_rows_without_top_z"),
            )  # fmt: skip
        return out

    def _calibrate(self, scores: FloatArray, keep: np.ndarray, frame: int) -> FloatArray:
        """Raw scores -> calibrated ranks (rows not kept pass through). The raw scores of the
        first frames are checked against the fit (``ScoreCalibration.off_scale``): for range as
        soon as there are ``MIN_DETECTIONS_TO_CHECK_RANGE``, in full at
        ``MIN_DETECTIONS_TO_CHECK``; the first check that finds them off the scale is the last."""
        cal = self._calibration
        assert cal is not None
        if self._raw_scores is not None:
            before = sum(map(len, self._raw_scores))
            self._raw_scores.append(scores[keep])
            n = before + int(keep.sum())
            full = n >= MIN_DETECTIONS_TO_CHECK
            if full or before < MIN_DETECTIONS_TO_CHECK_RANGE <= n:  # the range check's frame
                seen = np.concatenate(self._raw_scores)
                off = cal.check(seen, f"the first {n} 3D detections, up to frame {frame}")
                if off:
                    self.stats.scores_off_scale = 1
                if off or full:
                    self._raw_scores = None
        out = scores.copy()
        out[keep] = cal(scores[keep])
        return out

    def _check_box_measure(
        self, values: np.ndarray | None, n: int, cols: int, field: str, frame: int
    ) -> np.ndarray | None:
        """``dets3d.<field>`` as float64 of shape (n,) (``cols`` 1) or (n, cols): one measurement
        per 3D box from the LiDAR points, a NaN row where the box had none. TrackerInputError
        for the wrong shape or type, and naming the first row with an infinite value or only
        partly NaN."""
        if values is None:
            return None
        arr = np.asarray(values)
        shape = (n,) if cols == 1 else (n, cols)
        if arr.shape != shape or (n and arr.dtype.kind not in "fiu"):
            raise TrackerInputError(
                f"frame {frame}: dets3d.{field} must be {shape} numbers, got {arr.shape} "
                f"{arr.dtype}"
            )
        arr = arr.astype(np.float64)
        rows = arr.reshape(n, cols)
        nan = np.isnan(rows)
        bad = np.flatnonzero(np.isinf(rows).any(axis=1) | (nan.any(axis=1) & ~nan.all(axis=1)))
        if len(bad):
            raise TrackerInputError(
                f"frame {frame}: dets3d.{field} row {bad[0]} is {arr[bad[0]].tolist()} (a NaN "
                "row marks a box without points; each value must be finite otherwise)"
            )
        return arr

    def _refine_boxes(
        self,
        d3: Detections3D,
        field: str,
        key: str,
        rule: Callable[[FloatArray, np.ndarray], tuple[FloatArray, np.ndarray]],
        counters: tuple[str, str, str],
    ) -> Detections3D:
        """``d3`` with its boxes rebuilt by ``rule(boxes, d3.<field>)`` (the rule of config
        ``key``: ``tracking/centroid.py``, ``tracking/ground.py``), which returns the boxes and
        which rows it changed. ``counters``: the ``TrackerStats`` fields of the rows changed,
        of those kept, and of rows left as they were because the frame carried no ``field``
        (warned about once)."""
        changed, kept, missing = counters
        measured = getattr(d3, field)
        if measured is None:
            if len(d3) and not getattr(self.stats, missing):
                log.warning(
                    "%s is set but the 3D detections carry no %s (saved before the detection "
                    "block measured it, or boxes from elsewhere): their boxes are left as they "
                    "are (TrackerStats.%s counts them)",
                    key, field, missing,
                )  # fmt: skip
            setattr(self.stats, missing, getattr(self.stats, missing) + len(d3))
            return d3
        boxes, used = rule(d3.boxes, measured)
        setattr(self.stats, changed, getattr(self.stats, changed) + int(used.sum()))
        setattr(self.stats, kept, getattr(self.stats, kept) + int((~used).sum()))
        return dataclasses.replace(d3, boxes=boxes)

    def _check_points(self, points: np.ndarray | None, n: int, frame: int) -> np.ndarray | None:
        """(n,) int64 LiDAR point counts of the 3D boxes, else TrackerInputError."""
        if points is None:
            return None
        arr = np.asarray(points)
        if arr.shape != (n,) or (n and not np.issubdtype(arr.dtype, np.integer)):
            raise TrackerInputError(
                f"frame {frame}: dets3d.points must be ({n},) integer point counts, got "
                f"{arr.shape} {arr.dtype}"
            )
        return arr.astype(np.int64)

    def _demote_thin_boxes(
        self, d3: Detections3D, d2: Detections2D, frame: int
    ) -> tuple[Detections3D, Detections2D]:
        """3D detections whose box holds fewer than ``lifecycle.min_box_points`` LiDAR points
        become 2D-only detections (appended after ``d2``'s rows); those without a 2D box are
        dropped. Both counted in ``stats``."""
        k = self.cfg.lifecycle.min_box_points
        if k <= 0 or d3.points is None or not len(d3):
            return d3, d2
        thin = d3.points < k
        if not thin.any():
            return d3, d2
        moved = d3.select(thin)
        has2d: np.ndarray = np.zeros(len(moved), dtype=bool)
        if moved.boxes2d is not None:
            has2d = np.asarray(np.isfinite(moved.boxes2d).all(axis=1), dtype=bool)
        self.stats.thin_boxes_to_2d += int(thin.sum())
        self.stats.thin_boxes_dropped += int((~has2d).sum())
        moved = moved.select(has2d)
        if not len(moved):
            return d3.select(~thin), d2
        if len(d2) and (d2.features is None) != (moved.features2d is None):
            raise TrackerInputError(
                f"frame {frame}: lifecycle.min_box_points makes {len(moved)} 3D detections "
                "2D-only, but only one of dets2d.features and dets3d.features2d is given "
                "(give both or neither)"
            )
        assert moved.boxes2d is not None
        feats = moved.features2d
        if len(d2) and feats is not None:
            feats = np.concatenate([np.asarray(d2.features, np.float64), feats])
        merged = Detections2D(
            np.concatenate([d2.boxes, moved.boxes2d]),
            np.concatenate([d2.scores, moved.scores]),
            feats,
        )
        return d3.select(~thin), merged

    def _check_boxes3d(self, d: Detections3D, frame: int) -> tuple[FloatArray, FloatArray]:
        """(N, 7) boxes and (N,) scores as float64, else TrackerInputError."""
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
        return boxes, scores

    def _valid_rows3d(self, boxes: FloatArray, scores: FloatArray, frame: int) -> np.ndarray:
        """(N,) rows with finite boxes (sizes > 0) and scores; the others reported."""
        keep = np.ones(len(boxes), dtype=bool)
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
        return keep

    def _check_feat3d(
        self, feats: np.ndarray | None, n: int, frame: int, keep: np.ndarray
    ) -> FloatArray | None:
        """(n, F) float64 features of the length of earlier frames; rows with a non-finite
        feature are reported and cleared in ``keep`` (in place)."""
        if feats is None:
            return None
        arr = np.asarray(feats, dtype=np.float64)
        if arr.ndim != 2 or len(arr) != n:
            raise TrackerInputError(
                f"frame {frame}: dets3d.features must be (N={n}, F), got {arr.shape}"
            )
        if self._feat_dim is None and n:
            self._feat_dim = arr.shape[1]
        if n and arr.shape[1] != self._feat_dim:
            raise TrackerInputError(
                f"frame {frame}: dets3d.features has length {arr.shape[1]}, "
                f"earlier frames had {self._feat_dim}"
            )
        for row in np.nonzero(keep & ~np.isfinite(arr).all(axis=1))[0]:
            self._bad(
                f"frame {frame}: 3D detection row {row} feature not finite", "skipped_rows_3d"
            )
            keep[row] = False
        return arr

    def _check_boxes2d_of_3d(self, b2: np.ndarray | None, n: int, frame: int) -> FloatArray | None:
        """(n, 4) float64 copy of the 3D detections' 2D boxes; a broken box is reported and NaN
        (the 3D detection stays)."""
        if b2 is None:
            return None
        out = np.asarray(b2, dtype=np.float64).copy()
        if out.shape != (n, 4):
            raise TrackerInputError(
                f"frame {frame}: dets3d.boxes2d must be ({n}, 4), got {out.shape}"
            )
        given = ~np.isnan(out).all(axis=1)
        broken = given & (
            ~np.isfinite(out).all(axis=1) | (out[:, 2] <= out[:, 0]) | (out[:, 3] <= out[:, 1])
        )
        for row in np.nonzero(broken)[0]:
            self._bad(
                f"frame {frame}: 3D detection row {row} boxes2d {out[row].tolist()} "
                "(need finite x1 < x2, y1 < y2); its 2D box is ignored",
                "dropped_boxes2d",
            )
            out[row] = np.nan
        return out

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
        """Checked 2D-only detections; bad rows skipped (or raised), rows below
        ``lifecycle.min_det_score_2d`` dropped."""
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
        keep = ~bad & (scores >= self.cfg.lifecycle.min_det_score_2d)
        return out if keep.all() else out.select(keep)

    # ------------------------------------------------------------------ the frame
    def measurements(self, frame: FrameInput) -> tuple[Detections3D, Detections2D]:
        """The detections association sees in ``frame``: rows checked (bad ones skipped or
        raised), 3D scores calibrated, rows under ``min_det_score`` / ``min_det_score_2d``
        dropped, 3D boxes refined by the centroid and ground rules, thin 3D boxes demoted to 2D
        (``step`` calls it first). Counts into ``stats``; the tracks are not touched, so a
        reference tracker can take the same rows (``tracking.evaluation.oracle_association``)."""
        f = int(frame.frame)
        d3 = self._clean3d(frame.dets3d, f)
        d2 = self._clean2d(frame.dets2d, f)
        return self._demote_thin_boxes(d3, d2, f)

    def step(self, frame: FrameInput) -> TrackSet:
        """Advance to ``frame`` (strictly after the previous one) and return its reported tracks."""
        f = int(frame.frame)
        if self._last_frame is not None and f <= self._last_frame:
            raise TrackerInputError(
                f"frame {f} given after frame {self._last_frame}: frames must strictly increase"
            )
        d3, d2 = self.measurements(frame)
        when = self.clock.advance(f, frame.timestamp, lambda m: self._bad(m, "bad_timestamps"))
        self._last_frame = f
        self.stats.frames += 1
        if when.gap:
            self._end_all(f, when)
        self._predict(when)
        gate3 = self._associate_and_update(d3, d2)
        self._advance_lifecycle(gate3, d3)
        return self._output(f)

    def _end_all(self, frame: int, when: FrameTime) -> None:
        """A gap beyond ``lifecycle.max_gap_s``: every track ends (its id is never reused)."""
        n = len(self._tracks)
        self.stats.gaps += 1
        self.stats.ended_by_gap += n
        if n:
            log.info(
                "frame %d: %.3g s since the previous frame (> lifecycle.max_gap_s %.3g s, %s): "
                "%d tracks ended",
                frame, when.dt_s, self.cfg.lifecycle.max_gap_s, when.timed_by, n,
            )  # fmt: skip
        self._tracks = _Tracks.empty()
        self._lost = LostTracks()

    def _predict(self, when: FrameTime) -> None:
        tr = self._tracks
        if not len(tr.x):
            return
        F = kalman.transition(when.dt_s)
        Q = kalman.process_noise(self.cfg.kalman, when.periods)
        tr.x, tr.P = kalman.predict(tr.x, tr.P, F, Q)

    def _associate_and_update(self, d3: Detections3D, d2: Detections2D) -> np.ndarray:
        """Both rounds on the predicted tracks; returns the (T, M) 3D gate (for births)."""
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
        return gate3

    def _advance_lifecycle(self, gate3: np.ndarray, d3: Detections3D) -> None:
        """State machine, deletions, then births from the 3D detections outside every gate."""
        tr = self._tracks
        before = tr.state
        tr.state, tr.hits, tr.misses = self.lifecycle.advance(
            tr.state, tr.hits, tr.misses, tr.matched
        )
        tr.hit_xy[tr.matched] = tr.x[tr.matched, :2]
        tr.hit_t[tr.matched] = self.clock.now_s
        duplicate = self._delete_duplicates()
        if self._reid_max_d2 is not None and tr.feat is not None:
            self._reidentify(before, duplicate)
        alive = tr.state != DELETED
        if not alive.all():
            self._tracks = tr.select(alive)
        if len(d3):
            born = birth_mask(gate3, d3.scores, self.cfg.lifecycle.birth_min_score)
            self.stats.births_below_score += int((~gate3.any(axis=0) & ~born).sum())
            if born.any():
                self._birth(d3.select(born))

    def _delete_duplicates(self) -> np.ndarray:
        """``lifecycle.merge_within_m``: confirmed tracks that coincide with an older one are
        deleted (``tracking.coincident``); returns the (T,) mask of them."""
        tr, mw = self._tracks, self.cfg.lifecycle.merge_within_m
        duplicate = np.zeros(len(tr.x), dtype=bool)
        if mw is None:
            return duplicate
        conf = np.flatnonzero(tr.state == CONFIRMED)
        duplicate[conf] = coincident(tr.x[conf, :2], tr.ids[conf], mw)
        tr.state[duplicate] = DELETED
        self.stats.duplicates_deleted += int(duplicate.sum())
        return duplicate

    def _reidentify(self, before: np.ndarray, duplicate: np.ndarray) -> None:
        """Ended confirmed tracks (not the ``duplicate`` ones) join the pool of lost tracks;
        tracks confirmed in this frame take the id of the lost track they match
        (``tracking.lost_tracks``)."""
        tr, lc = self._tracks, self.cfg.lifecycle
        assert tr.feat is not None and self._reid_max_d2 is not None
        assert lc.reid_window_s is not None
        ended = (before == CONFIRMED) & (tr.state == DELETED) & ~duplicate
        if ended.any():
            self._lost.add(tr.ids[ended], tr.feat[ended], tr.hit_xy[ended], tr.hit_t[ended])
        self._lost.expire(self.clock.now_s, lc.reid_window_s)
        new = np.flatnonzero((before == TENTATIVE) & (tr.state == CONFIRMED))
        if not len(new) or not len(self._lost):
            return
        old = self._lost.claim(
            tr.feat[new], tr.x[new, :2], self.clock.now_s,
            self._reid_max_d2, lc.reid_radius_m, lc.reid_max_speed_mps,
        )  # fmt: skip
        took = old >= 0
        tr.ids[new[took]] = old[took]
        self.stats.reidentified += int(took.sum())

    def _pda(
        self,
        rows: np.ndarray,
        J: FloatArray | None,
        R: FloatArray,
        innovation: FloatArray,
        local: np.ndarray,
        beta: FloatArray,
        beta0: FloatArray,
        s_inv: FloatArray | None = None,
    ) -> None:
        """PDA update of the tracks ``rows`` (their pairs: ``local`` into rows); sizes floored."""
        tr = self._tracks
        x, P = kalman.pda_update(
            tr.x[rows], tr.P[rows], J, R, innovation, local, beta, beta0, s_inv
        )
        x[:, 3:6] = np.maximum(x[:, 3:6], MIN_SIZE)
        tr.x[rows], tr.P[rows] = x, P

    # ------------------------------------------------------------------ round 1: 3D
    def _prediction_3d(self) -> MeasurementPrediction:
        tr, kc = self._tracks, self.cfg.kalman
        S = tr.P[:, :7, :7] + self._R3
        return MeasurementPrediction(
            mean=tr.x[:, :7],
            s_inv=np.linalg.inv(S),
            residual=lambda z, h: kalman.innovation_3d(z, h, kc.heading_flip),
            s_trace=np.trace(S, axis1=1, axis2=2),
            prefilter_dims=3,
        )

    def _uses_appearance(self, det_feat: FloatArray | None, track_feat: FloatArray | None) -> bool:
        ac = self.cfg.association
        return (
            ac.use_appearance
            and ac.cost != "iou"
            and det_feat is not None
            and track_feat is not None
        )

    def _cost_3d(self, d3: Detections3D) -> CostChoice:
        tr, ac = self._tracks, self.cfg.association

        def iou(ti: np.ndarray, dj: np.ndarray) -> FloatArray:
            return iou3d_cost(tr.x[ti, :7], d3.boxes[dj]) / ac.iou_temperature

        feat, dfeat = tr.feat, d3.features
        if feat is None or dfeat is None or not self._uses_appearance(dfeat, feat):
            return CostChoice(iou)

        def app(ti: np.ndarray, dj: np.ndarray) -> FloatArray:
            off = ac.appearance_offset if ac.cost == "sum" else 0.0
            return (appearance_cost(feat[ti], dfeat[dj]) - off) / ac.appearance_temperature

        return CostChoice(iou, app, ac.cost)

    def _round_3d(self, d3: Detections3D) -> np.ndarray:
        """Round 1 (3D detections): associate, dual update, record matches; returns the gate."""
        ac = self.cfg.association
        assoc = associate(self._prediction_3d(), d3.boxes, self._cost_3d(d3), self._params3)
        if not assoc.n_pairs:
            return assoc.gate
        clusters = assoc.clusters
        self.stats.huge_clusters += assoc.huge_clusters
        if len(clusters.multi):
            self.stats.multi_track_clusters += len(clusters.multi)
            big = int(np.bincount(clusters.track_label).max())
            self.stats.largest_cluster = max(self.stats.largest_cluster, big)
        self._pda(
            assoc.rows,
            None,
            self._R3,
            assoc.innovation,
            assoc.local,
            assoc.pair_beta,
            assoc.beta0[assoc.rows],
            assoc.s_inv[assoc.rows],
        )
        if ac.update_2d and self.box_model is not None and d3.boxes2d is not None:
            self._update_2d(assoc, d3.boxes2d)
        self._record_3d(assoc, d3)
        return assoc.gate

    def _update_2d(self, assoc: Association, boxes2d: FloatArray) -> None:
        """Dual update: PDA EKF with the 2D boxes of the same detections and marginals."""
        tr, model = self._tracks, self.box_model
        assert model is not None
        ti, dj = assoc.track, assoc.det
        has = ~np.isnan(boxes2d[dj]).any(axis=1)
        ti, dj = ti[has], dj[has]
        if not len(ti):
            return
        rows, local = distinct_rows(ti, len(tr.x))
        hull, ok, J = model.hull_and_jacobian(tr.x[rows, :7])
        if self.cfg.association.skip_2d_update_if_truncated:
            ok &= model.inside_image(hull)
        if not ok.all():
            keep = ok[local]
            ti, dj, local = ti[keep], dj[keep], local[keep]
            if not len(ti):
                return
            rows, local = distinct_rows(ti, len(tr.x))
            hull, J = hull[ok], J[ok]
        b = assoc.beta[ti, dj]
        b0 = 1.0 - np.bincount(local, b, len(rows))
        nu = model.residual(boxes2d[dj], hull[local])
        self._pda(rows, J, self._R2, nu, local, b, np.clip(b0, 0, 1))

    def _record_3d(self, assoc: Association, d3: Detections3D) -> None:
        """Matches of round 1: hits and scores, this frame's boxes, appearance refresh."""
        tr, ac = self._tracks, self.cfg.association
        mt, md = assoc.matches(ac.p_assn)
        tr.matched[mt] = True
        tr.score_sum[mt] += d3.scores[md]
        tr.box3d[mt] = d3.boxes[md]
        hit_p = self.cfg.lifecycle.hit_min_prob
        if hit_p is not None:
            extra_hit = (1.0 - assoc.beta0 >= hit_p) & ~tr.matched
            if extra_hit.any():
                w = assoc.beta[extra_hit]
                tr.score_sum[extra_hit] += (w @ d3.scores) / w.sum(axis=1)
                tr.matched[extra_hit] = True
        if d3.boxes2d is not None:
            tr.box2d[mt] = d3.boxes2d[md]
        if tr.feat is not None and d3.features is not None:
            if self._uses_appearance(d3.features, tr.feat):
                m = ac.appearance_momentum
                old = tr.feat[mt]
                new = d3.features[md]
                tr.feat[mt] = np.where(np.isfinite(old), m * old + (1.0 - m) * new, new)
            else:
                tr.feat[mt] = d3.features[md]
        if d3.features2d is not None:
            tr.ensure("feat2d", d3.features2d.shape[1])[mt] = d3.features2d[md]

    # ------------------------------------------------------------------ round 2: 2D only
    def _round_2d(self, d2: Detections2D) -> None:
        """Round 2: tracks unmatched in round 1 against the 2D-only detections (PDA EKF)."""
        tr, ac, model = self._tracks, self.cfg.association, self.box_model
        assert model is not None
        cand = np.nonzero(~tr.matched)[0]
        hull, ok, J = model.hull_and_jacobian(tr.x[cand, :7])
        cand, hull, J = cand[ok], hull[ok], J[ok]
        if not len(cand):
            return
        S = J @ tr.P[cand] @ J.transpose(0, 2, 1) + self._R2
        pred = MeasurementPrediction(hull, np.linalg.inv(S), model.residual)
        assoc = associate(pred, d2.boxes, self._cost_2d(d2, cand, hull), self._params2)
        if not assoc.n_pairs:
            return
        rows = assoc.rows
        self._pda(
            cand[rows],
            J[rows],
            self._R2,
            assoc.innovation,
            assoc.local,
            assoc.pair_beta,
            assoc.beta0[rows],
        )
        mt, md = assoc.matches(ac.p_assn)
        if ac.count_2d_only_as_hit:
            tr.matched[cand[mt]] = True
            tr.score_sum[cand[mt]] += d2.scores[md]
        tr.box2d[cand[mt]] = d2.boxes[md]
        if d2.features is not None:
            tr.ensure("feat2d", d2.features.shape[1])[cand[mt]] = d2.features[md]

    def _cost_2d(self, d2: Detections2D, cand: np.ndarray, hull: FloatArray) -> CostChoice:
        ac, f2, df2 = self.cfg.association, self._tracks.feat2d, d2.features

        def iou(li: np.ndarray, dj: np.ndarray) -> FloatArray:
            return iou2d_cost(hull[li], d2.boxes[dj]) / ac.iou2d_temperature

        if f2 is None or df2 is None or not self._uses_appearance(df2, f2):
            return CostChoice(iou)

        def app(li: np.ndarray, dj: np.ndarray) -> FloatArray:
            return appearance_cost(f2[cand[li]], df2[dj]) / ac.appearance_temperature

        # 'sum' is calibrated on the fused feature (appearance_llr); the 2D-only round compares
        # re-id features, whose distances have another scale, so it keeps the paper's rule
        return CostChoice(iou, app, "entropy" if ac.cost == "sum" else ac.cost)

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
            x=x,
            P=P,
            ids=ids,
            state=state,
            hits=hits,
            misses=misses,
            score_sum=d.scores.copy(),
            feat=feat,
            feat2d=f2,
            box2d=b2,
            box3d=d.boxes.copy(),
            matched=np.ones(n, bool),
            hit_xy=x[:, :2].copy(),
            hit_t=np.full(n, self.clock.now_s),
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
        boxes = x[:, :7].copy()  # a copy: the 2D boxes below project the filtered state
        if oc.box3d == "detection":
            det3d = tr.box3d[keep]
            has3 = ~np.isnan(det3d[:, 0])
            boxes[has3] = det3d[has3]
        if oc.yaw_from_motion_speed is not None:
            boxes[:, kalman.YAW] = kalman.motion_yaw(
                boxes[:, kalman.YAW], x[:, 7:9], oc.yaw_from_motion_speed
            )
        return TrackSet(
            frame=frame,
            ids=tr.ids[keep],
            boxes=boxes,
            velocities=x[:, 7:9],
            boxes2d=self._output_boxes2d(x, tr.box2d[keep]),
            scores=mean_score[keep],
            confirmed=tr.state[keep] == CONFIRMED,
            hits=tr.hits[keep],
            updated=tr.matched[keep],
        )

    def _output_boxes2d(self, x: FloatArray, det2d: FloatArray) -> FloatArray:
        """(k, 4) reported image boxes of the reported states x (k, 9): the matched detection's
        box ('detection') where there is one, else the projected hull as the camera reports
        boxes; NaN without a box model or where the projection is invalid."""
        k = len(x)
        boxes2d = np.full((k, 4), np.nan)
        if self.box_model is None or not k:
            return boxes2d
        need: np.ndarray = np.ones(k, dtype=bool)
        if self.cfg.output.box2d == "detection":
            has = ~np.isnan(det2d[:, 0])
            boxes2d[has] = det2d[has]
            need = np.logical_not(has)
        if need.any():
            hull, ok = self.box_model.project(x[need, :7])
            hull = self.box_model.to_image(hull)
            hull[~ok] = np.nan
            boxes2d[need] = hull
        return boxes2d

    @property
    def num_tracks(self) -> int:
        return len(self._tracks.x)
