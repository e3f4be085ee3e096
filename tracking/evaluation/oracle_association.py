"""Reference trackers that know the labels: what perfect association makes of a run's detections.

``perfect_association`` gives each detection its person's id, by the evaluator's own similarity
(rotated 3D IoU, CLEAR threshold, range limit of ``JrdbRules``), and drops every other detection.
It reports each detection as it came (no filtering, no coasting) with no false box and no identity
switch, so its MOTA is the share of labelled boxes the detections found, an upper bound for any
tracker that reports only detected frames. ``fill_gaps`` adds the frames an offline tracker could
bridge: a gap of at most ``max_gap`` frames between two detections of one person, linearly
interpolated. Neither is a strict bound on HOTA: a filter's smoothed box can overlap its label
more than the raw detection does, and an online tracker's coasting box can land on its person
outside a bridged gap.

Boxes are JRDB base-frame ``(N, 7) [x, y, z, l, w, h, yaw]`` (``tracking.io.jrdb.results``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import linear_sum_assignment

from tracking.evaluation.clear import EPS
from tracking.evaluation.jrdb import JrdbRules, in_range, scored_rows
from tracking.geometry.iou import iou3d
from tracking.geometry.transforms import wrap_angle
from tracking.io.jrdb.results import JRDBTracks


def match_frame(
    gt_boxes: ArrayLike, det_boxes: ArrayLike, threshold: float
) -> list[tuple[int, int]]:
    """(label row, detection row) pairs of one frame: the most pairs at 3D IoU >= ``threshold``
    (to CLEAR's float tolerance ``EPS``), and among those the largest summed IoU (Hungarian on
    ``-(K + IoU)``, K above any IoU sum)."""
    g = np.asarray(gt_boxes, np.float64).reshape(-1, 7)
    d = np.asarray(det_boxes, np.float64).reshape(-1, 7)
    if not len(g) or not len(d):
        return []
    iou = iou3d(g, d)
    ok = iou >= threshold - EPS
    weight = np.where(ok, float(len(g) + len(d) + 1) + iou, 0.0)
    rows, cols = linear_sum_assignment(-weight)
    return [(int(r), int(c)) for r, c in zip(rows, cols, strict=True) if ok[r, c]]


def perfect_association(
    gt: JRDBTracks, det_frames: ArrayLike, det_boxes: ArrayLike, rules: JrdbRules | None = None
) -> JRDBTracks:
    """The detections (frames (N,), boxes (N, 7)) matched per frame to the labels in ``gt``
    (``match_frame`` at ``rules.clear_threshold``; the labels the protocol scores,
    ``scored_rows``, and the detections ``in_range``), each with its label's track id; unmatched
    detections are left out. ``rules``: the evaluator's (``JrdbRules()`` when None)."""
    rules = rules or JrdbRules()
    frames = np.asarray(det_frames, np.int64).reshape(-1)
    boxes = np.asarray(det_boxes, np.float64)
    if boxes.shape != (len(frames), 7):
        raise ValueError(
            f"perfect_association: det_boxes must be ({len(frames)}, 7), one per frame given, "
            f"got {boxes.shape}"
        )
    bad = np.flatnonzero(~np.isfinite(boxes).all(axis=1))
    if len(bad):
        raise ValueError(
            f"perfect_association: detection row {bad[0]} (frame {frames[bad[0]]}) has a "
            f"non-finite box {boxes[bad[0]].tolist()}"
        )
    near = in_range(boxes, rules)
    g_sel = scored_rows(gt, rules)
    out_f, out_id, out_b = [], [], []
    for f in np.unique(frames[near]):
        di = np.flatnonzero(near & (frames == f))
        gi = g_sel[gt.frame[g_sel] == f]
        for r, c in match_frame(gt.boxes[gi], boxes[di], rules.clear_threshold):
            out_f.append(int(f))
            out_id.append(int(gt.track_id[gi[r]]))
            out_b.append(boxes[di[c]])
    return JRDBTracks.from_arrays(out_f, out_id, np.reshape(out_b, (-1, 7)))


def fill_gaps(tracks: JRDBTracks, max_gap: int) -> JRDBTracks:
    """``tracks`` with every gap of 1 to ``max_gap`` frames between two rows of one id filled:
    box values linearly interpolated, yaw along the shorter arc (wrapped to [-pi, pi)), score 1.
    Rows sorted by (frame, id)."""
    if max_gap < 0:
        raise ValueError(f"max_gap must be >= 0, got {max_gap}")
    f_all, id_all, b_all = [tracks.frame], [tracks.track_id], [tracks.boxes]
    for tid in np.unique(tracks.track_id):
        rows = np.flatnonzero(tracks.track_id == tid)
        rows = rows[np.argsort(tracks.frame[rows], kind="stable")]
        for a, b in zip(rows[:-1], rows[1:], strict=True):
            t0, t1 = int(tracks.frame[a]), int(tracks.frame[b])
            if not 1 < t1 - t0 <= max_gap + 1:
                continue
            w = (np.arange(t0 + 1, t1) - t0)[:, None] / (t1 - t0)
            b0, b1 = tracks.boxes[a], tracks.boxes[b]
            step = b1 - b0
            step[6] = wrap_angle(step[6])
            fill = b0 + w * step
            fill[:, 6] = wrap_angle(fill[:, 6])
            f_all.append(np.arange(t0 + 1, t1))
            id_all.append(np.full(t1 - t0 - 1, tid))
            b_all.append(fill)
    f, ids, boxes = np.concatenate(f_all), np.concatenate(id_all), np.concatenate(b_all)
    order = np.lexsort((ids, f))
    return JRDBTracks.from_arrays(f[order], ids[order], boxes[order])
