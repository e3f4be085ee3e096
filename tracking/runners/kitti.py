"""Batch runner over KITTI precomputed detections: PointRCNN 3D + RRC 2D -> KITTI result files.

Per frame, each PointRCNN detection is paired with an RRC box by 2D IoU (Hungarian on the
PointRCNN box's own projection; IoU >= ``iou_2d3d_min``): the pair is a 3D detection with a 2D
box for the dual update. RRC boxes left unpaired become 2D-only detections. Boxes move from the
rectified camera frame to the KITTI ground frame on input and back on output.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from tracking.box_models import PinholeBoxModel
from tracking.config import LifecycleConfig, OutputConfig, TrackerConfig
from tracking.geometry.boxes import ground_to_kitti_camera, observation_angle
from tracking.geometry.iou import iou2d
from tracking.io.errors import DataFormatError
from tracking.io.kitti.calib import KittiCalib, read_kitti_calib
from tracking.io.kitti.detections import (
    Detections2DTable,
    Detections3DTable,
    read_pointrcnn_detections,
    read_rrc_detections,
)
from tracking.io.kitti.labels import KittiObjects, write_tracking_file
from tracking.io.kitti.layout import KittiTrackingLayout
from tracking.scores import ScoreCalibration
from tracking.tracker import Tracker
from tracking.tracker2d import Tracker2D
from tracking.types import Detections2D, Detections3D, FrameInput, TrackSet

log = logging.getLogger(__name__)

KITTI_CLASSES = ("Car", "Pedestrian", "Cyclist")


@dataclass
class KittiRunnerConfig:
    """How KITTI detection files become tracker frames."""

    iou_2d3d_min: float = 0.5  # PointRCNN-RRC pairing threshold on 2D IoU
    rrc_min_score: float = 0.5  # unpaired RRC boxes below this are not used as 2D-only detections
    use_rrc: bool = True  # False: PointRCNN only (no dual update, no 2D-only round)
    # 'fusion': the JRMOT tracker on PointRCNN + RRC; '2d': the pixel-space 2D variant
    # (tracking.tracker2d) on the RRC boxes alone (its result rows carry no 3D box)
    mode: str = "fusion"
    # KITTI images are 1224-1242 x 370-376 and calib files do not say which: clipping only
    image_width: int = 1242
    image_height: int = 375
    # A bad line of a detection file (junk, wrong column count, impossible box, frame past the
    # sequence): "skip" it (counted, named in one warning and the report) or "raise" (--strict).
    on_bad_line: str = "skip"


def pair_2d_3d(
    boxes2d_of_3d: np.ndarray, rrc: np.ndarray, iou_min: float
) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (3D row, RRC row) with maximal total IoU, each pair's IoU >= ``iou_min``."""
    if not len(boxes2d_of_3d) or not len(rrc):
        e = np.zeros(0, dtype=np.int64)
        return e, e
    iou = iou2d(boxes2d_of_3d, rrc)
    r, c = linear_sum_assignment(iou, maximize=True)
    ok = iou[r, c] >= iou_min
    return r[ok], c[ok]


def kitti_frames(
    d3: Detections3DTable, d2: Detections2DTable | None, n_frames: int, rc: KittiRunnerConfig
) -> list[FrameInput]:
    """One ``FrameInput`` per frame 0..n_frames-1 (ground-frame boxes, camera-2 pixels)."""
    boxes3d = d3.boxes3d()
    idx3 = _group(d3.frame, n_frames)
    idx2 = _group(d2.frame, n_frames) if d2 is not None else None
    frames = []
    for f in range(n_frames):
        i3 = idx3[f]
        b3, s3, p3 = boxes3d[i3], d3.score[i3], d3.boxes2d[i3]
        b2d = np.full((len(i3), 4), np.nan)
        dets2d = Detections2D()
        if idx2 is not None and d2 is not None and rc.mode == "2d":
            i2 = idx2[f]
            rrc, rs = d2.boxes[i2], d2.score[i2]
            dets2d = Detections2D(rrc[rs >= rc.rrc_min_score], rs[rs >= rc.rrc_min_score])
        elif idx2 is not None and d2 is not None:
            i2 = idx2[f]
            rrc, rs = d2.boxes[i2], d2.score[i2]
            r, c = pair_2d_3d(p3, rrc, rc.iou_2d3d_min)
            b2d[r] = rrc[c]
            free = np.ones(len(i2), dtype=bool)
            free[c] = False
            free &= rs >= rc.rrc_min_score
            dets2d = Detections2D(rrc[free], rs[free])
        frames.append(FrameInput(f, Detections3D(b3, s3, b2d), dets2d))
    return frames


def _group(frame: np.ndarray, n_frames: int) -> list[np.ndarray]:
    order = np.argsort(frame, kind="stable")
    bounds = np.searchsorted(frame[order], np.arange(n_frames + 1))
    return [order[bounds[f] : bounds[f + 1]] for f in range(n_frames)]


def kitti_box_model(calib: KittiCalib, rc: KittiRunnerConfig) -> PinholeBoxModel:
    return PinholeBoxModel(calib.camera(2, width=rc.image_width, height=rc.image_height))


def track_sequence(frames: list[FrameInput], tracker: Tracker) -> list[TrackSet]:
    """Run a fresh pass of ``tracker`` over the frames (it is reset first)."""
    tracker.reset()
    return [tracker.step(fr) for fr in frames]


def tracksets_to_kitti(tracksets: list[TrackSet], cls: str, source: str = "") -> KittiObjects:
    """KITTI tracking rows (camera frame, 2D boxes in camera-2 pixels) for one class."""
    rows = [t for t in tracksets if len(t)]
    if not rows:
        return KittiObjects.empty(source)
    frame = np.concatenate([np.full(len(t), t.frame) for t in rows])
    ids = np.concatenate([t.ids for t in rows])
    boxes = np.concatenate([t.boxes for t in rows])
    boxes2d = np.concatenate([t.boxes2d for t in rows])
    scores = np.concatenate([t.scores for t in rows])
    keep = ~np.isnan(boxes2d).any(axis=1)
    k = ground_to_kitti_camera(boxes[keep])
    no3d = np.isnan(k).any(axis=1)
    k[no3d] = [-1, -1, -1, -1000, -1000, -1000, -10]  # KITTI's placeholder for rows without 3D
    n = len(k)
    alpha = observation_angle(k)
    return KittiObjects(
        frame=frame[keep],
        track_id=ids[keep],
        type=np.full(n, cls, dtype="<U16"),
        truncated=np.zeros(n),
        occluded=np.zeros(n, dtype=np.int64),
        alpha=alpha,
        boxes2d=boxes2d[keep],
        hwl_xyz_ry=k,
        score=scores[keep],
        source=source,
    )


def _past_the_end(
    path: Path,
    frame: np.ndarray,
    n_frames: int,
    rc: KittiRunnerConfig,
    skipped: list[DataFormatError],
) -> np.ndarray:
    """Rows with a frame inside 0..n_frames-1; the others are bad lines (skipped or raised)."""
    out = np.flatnonzero(frame >= n_frames)
    if len(out):
        err = DataFormatError(
            path,
            f"{len(out)} detections at frames past the sequence's 0..{n_frames - 1} "
            f"(first: frame {frame[out[0]]})",
            field="frame",
        )
        if rc.on_bad_line == "raise":
            raise err
        skipped.extend([err] * len(out))
    return np.flatnonzero(frame < n_frames)


def track_level_filter(objs: KittiObjects, oc: OutputConfig) -> KittiObjects:
    """Offline post-processing over whole tracks (``output.track_score``, ``min_track_score``,
    ``min_track_boxes``): a track's final score is the running mean score of its last box."""
    if not len(objs.track_id) or (
        oc.track_score == "running"
        and oc.min_track_score == float("-inf")
        and oc.min_track_boxes <= 0
    ):
        return objs
    ids, inv, counts = np.unique(objs.track_id, return_inverse=True, return_counts=True)
    order = np.lexsort((np.arange(len(inv)), objs.frame, inv))  # by track, then frame, then row
    last = order[np.searchsorted(inv[order], np.arange(len(ids)), side="right") - 1]
    final = objs.score[last]
    keep_track = (final >= oc.min_track_score) & (counts >= oc.min_track_boxes)
    keep = keep_track[inv]
    score = final[inv] if oc.track_score == "final" else objs.score
    names = [f.name for f in fields(KittiObjects) if f.name not in ("source", "line", "score")]
    return KittiObjects(
        **{n: getattr(objs, n)[keep] for n in names}, score=score[keep], source=objs.source
    )


def load_kitti_sequence(
    root: Path,
    seq: str,
    cls: str,
    n_frames: int,
    rc: KittiRunnerConfig,
    calibration: ScoreCalibration | None = None,
    skipped: list[DataFormatError] | None = None,
) -> tuple[PinholeBoxModel, list[FrameInput]]:
    """Read calib + detections of one sequence and class into tracker frames; with a
    ``calibration`` the 3D scores enter as calibrated ranks (``tracking.scores``).

    Bad detection lines follow ``rc.on_bad_line``; skipped ones are appended to ``skipped``.
    """
    skipped = [] if skipped is None else skipped
    layout = KittiTrackingLayout(root)
    calib = read_kitti_calib(layout.calib(seq))
    p3 = layout.detections_3d(cls, seq)
    d3 = read_pointrcnn_detections(p3, on_bad_line=rc.on_bad_line, skipped=skipped)
    d3 = d3.select(_past_the_end(p3, d3.frame, n_frames, rc, skipped))
    if calibration is not None:
        calibration.check(d3.score, f"{cls} {seq} ({d3.source})")
        d3 = replace(d3, score=calibration(d3.score))
    d2 = None
    if rc.use_rrc:
        p2 = layout.detections_2d(cls, seq)
        if p2.is_file():
            d2 = read_rrc_detections(p2, on_bad_line=rc.on_bad_line, skipped=skipped)
            keep = _past_the_end(p2, d2.frame, n_frames, rc, skipped)
            d2 = Detections2DTable(d2.frame[keep], d2.boxes[keep], d2.score[keep], d2.source)
        else:
            log.warning("no RRC detections at %s: 3D only", p2)
    return kitti_box_model(calib, rc), kitti_frames(d3, d2, n_frames, rc)


ID_STRIDE = 1_000_000  # track ids of class k are offset by k * ID_STRIDE in a combined file


def concat_objects(parts: list[KittiObjects], source: str = "") -> KittiObjects:
    """Rows of several ``KittiObjects`` in order."""
    if not parts:
        return KittiObjects.empty(source)
    names = [f.name for f in fields(KittiObjects) if f.name not in ("source", "line")]
    return KittiObjects(
        **{n: np.concatenate([getattr(p, n) for p in parts]) for n in names}, source=source
    )


@dataclass
class KittiRunSummary:
    """What a run wrote: per class and sequence, detections read and tracks / boxes written."""

    # {class, sequence, detections, eligible (pass the birth score rules), tracks, boxes}
    rows: list[dict] = field(default_factory=list)

    def add(self, cls: str, seq: str, detections: int, eligible: int, objs: KittiObjects) -> None:
        tracks = len(np.unique(objs.track_id)) if len(objs.track_id) else 0
        self.rows.append(
            {"class": cls, "sequence": seq, "detections": detections, "eligible": eligible,
             "tracks": tracks, "boxes": len(objs.track_id)}
        )  # fmt: skip

    def totals(self) -> dict[str, dict[str, int]]:
        out: dict[str, dict[str, int]] = {}
        for r in self.rows:
            t = out.setdefault(
                r["class"], {"detections": 0, "eligible": 0, "tracks": 0, "boxes": 0}
            )
            for k in t:
                t[k] += r[k]
        return out

    def empty_classes(self) -> list[str]:
        """Classes that had detections and got no track written at all."""
        return [c for c, t in self.totals().items() if t["detections"] and not t["boxes"]]

    def rejected_classes(self) -> list[str]:
        """Classes that had detections of which none passes the birth score rules (an error: the
        rules do not fit these detections' score scale), a subset of ``empty_classes``."""
        return [c for c, t in self.totals().items() if t["detections"] and not t["eligible"]]

    def to_dict(self) -> dict:
        return {
            "totals": self.totals(),
            "empty_classes": self.empty_classes(),
            "rejected_classes": self.rejected_classes(),
            "rows": self.rows,
        }

    def table(self) -> str:
        cols = ("detections", "eligible", "tracks", "boxes")
        lines = [f"{'class':<11}{'seq':<6}" + "".join(f"{c:>11}" for c in cols)]
        for r in self.rows:
            lines.append(
                f"{r['class']:<11}{r['sequence']:<6}" + "".join(f"{r[c]:>11}" for c in cols)
            )
        for cls, t in self.totals().items():
            lines.append(f"{cls:<11}{'all':<6}" + "".join(f"{t[c]:>11}" for c in cols))
        return "\n".join(lines)


def _eligible(frames: list[FrameInput], lc: LifecycleConfig) -> int:
    """3D detections (in the tracker's score units) that pass the birth score rules."""
    low = max(lc.birth_min_score, lc.min_det_score)
    return int(sum(np.count_nonzero(fr.dets3d.scores >= low) for fr in frames))


def _why_empty(cls: str, cfg: TrackerConfig, cal: ScoreCalibration | None) -> str:
    rules = (
        f"lifecycle.birth_min_score={cfg.lifecycle.birth_min_score}, "
        f"lifecycle.min_det_score={cfg.lifecycle.min_det_score}, "
        f"output.min_mean_score={cfg.output.min_mean_score}"
    )
    if cal is None:
        return f"{cls}: raw-score rules ({rules}) may not fit this detector's score scale"
    return (
        f"{cls}: rules in calibrated units of detector {cal.detector!r} ({rules}); check the "
        "score-scale warning above"
    )


def run_kitti(
    root: str | Path,
    out_dir: str | Path,
    classes: str | list[str],
    config: TrackerConfig | dict[str, TrackerConfig],
    rc: KittiRunnerConfig | None = None,
    split: str = "train",
    sequences: list[str] | None = None,
) -> list[Path]:
    """Track every sequence of ``split`` for each class; write ``out_dir/SSSS.txt`` with the rows
    of all classes (one tracker per class and sequence); return the paths written.

    config: one config for all classes or ``{class: config}``. Skipped bad detection lines are
    logged in one warning; ``run_kitti_report`` also returns them.
    """
    return run_kitti_report(root, out_dir, classes, config, rc, split, sequences).paths


@dataclass
class KittiRunReport:
    """What a KITTI run wrote and what it skipped: ``skipped`` holds one ``DataFormatError``
    per bad detection line left out (file, line, field, problem)."""

    paths: list[Path]
    skipped: list[DataFormatError]
    tracks: KittiRunSummary = field(default_factory=lambda: KittiRunSummary())

    def summary(self) -> dict:
        """JSON-ready: the files written and the skipped lines, counted and named."""
        by_file: dict[str, int] = {}
        for err in self.skipped:
            by_file[err.path] = by_file.get(err.path, 0) + 1
        return {
            "files": [str(p) for p in self.paths],
            "skipped_detection_lines": len(self.skipped),
            "skipped_by_file": by_file,
            "skipped": list(dict.fromkeys(str(e) for e in self.skipped))[:100],
            **self.tracks.to_dict(),
        }


def warn_skipped(skipped: list[DataFormatError], limit: int = 5) -> None:
    """One warning for all skipped lines of a run: the count and the first ``limit`` named."""
    if skipped:
        named = list(dict.fromkeys(str(e) for e in skipped))  # past-the-end rows share one
        shown = "; ".join(named[:limit])
        more = f"; and {len(named) - limit} more" if len(named) > limit else ""
        log.warning("skipped %d bad detection lines: %s%s", len(skipped), shown, more)


def run_kitti_report(
    root: str | Path,
    out_dir: str | Path,
    classes: str | list[str],
    config: TrackerConfig | dict[str, TrackerConfig],
    rc: KittiRunnerConfig | None = None,
    split: str = "train",
    sequences: list[str] | None = None,
    summary_extra: dict | None = None,
) -> KittiRunReport:
    """``run_kitti`` returning the paths, the skipped bad lines and the per-class ``tracks``
    summary (all written to ``out_dir/summary.json``, after the keys of ``summary_extra``, e.g.
    the command that ran); a class that had detections but got no track written is logged as
    an error with the reason."""
    rc = rc or KittiRunnerConfig()
    skipped: list[DataFormatError] = []
    root, out = Path(root), Path(out_dir)
    classes = [classes] if isinstance(classes, str) else list(classes)
    configs = config if isinstance(config, dict) else {c: config for c in classes}
    cals = {c: ScoreCalibration.from_config(configs[c].scores, f"{c} preset") for c in classes}
    summary = KittiRunSummary()
    written = []
    for entry in KittiTrackingLayout(root).sequences(split):
        if sequences is not None and entry.name not in sequences:
            continue
        parts = []
        for k, cls in enumerate(classes):
            cal = cals[cls] if rc.mode != "2d" else None
            model, frames = load_kitti_sequence(
                root, entry.name, cls, entry.n_frames, rc, cal, skipped
            )
            if rc.mode == "2d":
                tracker2d = Tracker2D(configs[cls])
                sets = [tracker2d.step(fr) for fr in frames]
                objs = tracksets_to_kitti(sets, cls, entry.name)
            else:
                tracker = Tracker(configs[cls], model)
                objs = tracksets_to_kitti(track_sequence(frames, tracker), cls, entry.name)
            objs = track_level_filter(objs, configs[cls].output)  # offline, whole tracks
            n_dets = sum(
                len(fr.dets2d.scores) if rc.mode == "2d" else len(fr.dets3d.scores) for fr in frames
            )
            n_ok = n_dets if rc.mode == "2d" else _eligible(frames, configs[cls].lifecycle)
            summary.add(cls, entry.name, n_dets, n_ok, objs)
            if len(classes) > 1:
                objs = KittiObjects(
                    **{
                        f.name: getattr(objs, f.name)
                        for f in fields(KittiObjects)
                        if f.name not in ("track_id", "source", "line")
                    },
                    track_id=objs.track_id + k * ID_STRIDE,
                    source=objs.source,
                )
            parts.append(objs)
        path = out / f"{entry.name}.txt"
        write_tracking_file(path, concat_objects(parts, entry.name))
        written.append(path)
    for cls in summary.empty_classes():
        t = summary.totals()[cls]
        if cls in summary.rejected_classes():
            log.error(
                "EMPTY RESULT: %s had %d detections, none passes the birth score rules: %s",
                cls, t["detections"], _why_empty(cls, configs[cls], cals[cls]),
            )  # fmt: skip
        else:
            log.warning(
                "EMPTY RESULT: %s had %d detections (%d pass the birth rules) and every track was "
                "removed by the output rules (output.min_mean_score=%s, min_track_score=%s, "
                "min_track_boxes=%s)",
                cls, t["detections"], t["eligible"], configs[cls].output.min_mean_score,
                configs[cls].output.min_track_score, configs[cls].output.min_track_boxes,
            )  # fmt: skip
    warn_skipped(skipped)
    report = KittiRunReport(written, skipped, summary)
    out.mkdir(parents=True, exist_ok=True)
    body = {**(summary_extra or {}), **report.summary()}
    (out / "summary.json").write_text(json.dumps(body, indent=1) + "\n")
    return report
