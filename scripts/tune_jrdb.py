"""Tune the JRDB tracker on dumped detections, in-process, and score it (JRDB 3D rules).

First dump the detection block once per split (slow, ~1 s/frame):

    python -m jrmot_train.track raw --root RUN/data/sample_jrdb --split val --bundle RUN/bundle \
        --out /tmp/tune/val --save-detections --score-threshold 0.1

then sweep the tracker alone (fast):

    python scripts/tune_jrdb.py --root RUN/data/sample_jrdb --split val \
        --detections /tmp/tune/val/detections --preset jrdb_sample \
        --grid output.min_mean_score=0.3,0.4 --score-threshold 0.3 [--variants] [--diagnose]

Prints one JSON line per run: name, overrides, score threshold and HOTA/DetA/AssA/MOTA/IDF1/
IDSW/FP/FN. ``--variants`` runs the demo's variants (full pipeline, AB3DMOT-style, ablations)
with the same base overrides and score threshold. ``--diagnose`` prints the detections' score
and 3D-IoU distribution against the ground truth (TP: best IoU >= 0.3, the CLEAR threshold).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tracking.config import parse_overrides  # noqa: E402
from tracking.types import FrameInput  # noqa: E402

# tracker overrides of each variant, as in conf/demo/default.yaml (variants + ablations)
VARIANTS: dict[str, dict] = {
    "jrmot": {},
    "ab3dmot_style": {
        "association.cost": "iou",
        "association.use_appearance": False,
        "association.update_2d": False,
        "association.second_round_2d": False,
    },
    "no_2d_update": {"association.update_2d": False},
    "no_appearance": {"association.use_appearance": False},
    "no_second_round": {"association.second_round_2d": False},
}

KEYS = ("HOTA", "DetA", "AssA", "MOTA", "IDF1", "IDSW", "CLR_FP", "CLR_FN", "CLR_TP")


def threshold_frames(frames: list[FrameInput], score_threshold: float) -> list[FrameInput]:
    """The frames with detections (3D and 2D-only) scoring below ``score_threshold`` removed."""
    out = []
    for fr in frames:
        d3 = fr.dets3d.select(fr.dets3d.scores >= score_threshold)
        d2 = fr.dets2d.select(fr.dets2d.scores >= score_threshold)
        out.append(FrameInput(fr.frame, d3, d2))
    return out


def load_sequences(det_dir: Path) -> list[tuple[str, list[FrameInput]]]:
    from tracking.runners.npz import read_detections_npz

    files = sorted(Path(det_dir).glob("*.npz"))
    if not files:
        raise SystemExit(f"no .npz detection files in {det_dir}")
    return [read_detections_npz(p) for p in files]


def run_and_score(
    root: Path,
    split: str,
    sequences: list[tuple[str, list[FrameInput]]],
    camera,
    preset: str,
    overrides: dict,
    score_threshold: float,
    bundle: Path | None = None,
) -> dict:
    from models.fusion.calibration import calibrated_preset
    from tracking.pipeline.evaluate import evaluate_run
    from tracking.pipeline.results import write_sequence_outputs
    from tracking.pipeline.run import SequenceTracks
    from tracking.pipeline.tracker_setup import jrdb_tracker

    cfg, _ = calibrated_preset(preset, overrides, bundle)
    with tempfile.TemporaryDirectory() as tmp:
        for name, frames in sequences:
            frames = threshold_frames(frames, score_threshold)
            tracker = jrdb_tracker(cfg, camera)
            sets = [tracker.step(fr) for fr in frames]
            tracks = SequenceTracks.from_tracksets(name, sets, [fr.frame for fr in frames])
            write_sequence_outputs(Path(tmp), tracks, camera, ["jrdb"])
        m = evaluate_run(root, Path(tmp), split, [name for name, _ in sequences])
    return {k: round(float(m[k]), 2) if k not in ("IDSW",) else int(m[k]) for k in KEYS}


def diagnose(root: Path, sequences: list[tuple[str, list[FrameInput]]]) -> dict:
    """Score / best-IoU / range distribution of the 3D detections against the ground truth."""
    from tracking.evaluation.jrdb import read_jrdb_gt
    from tracking.geometry.iou import iou3d

    rows = []  # score, best iou, range, has2d
    n_gt = 0
    for name, frames in sequences:
        gt = read_jrdb_gt(root, name)
        near = np.hypot(gt.boxes[:, 0], gt.boxes[:, 1]) < 25.0
        for fr in frames:
            g = gt.boxes[(gt.frame == fr.frame) & near]
            n_gt += len(g)
            d = fr.dets3d
            best = iou3d(d.boxes, g).max(axis=1) if len(g) and len(d.boxes) else np.zeros(len(d))
            for i in range(len(d.boxes)):
                rows.append((d.scores[i], best[i], float(np.hypot(*d.boxes[i, :2]))))
    a = np.array(rows).reshape(-1, 3)
    tp = a[:, 1] >= 0.3
    out: dict[str, object] = {"n_dets": len(a), "n_gt_near": n_gt, "n_tp_iou0.3": int(tp.sum())}
    for thr in (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8):
        k = a[:, 0] >= thr
        out[f"score>={thr}"] = {"tp": int((tp & k).sum()), "fp": int((~tp & k).sum())}
    out["iou_hist_edges_0_0.1_0.3_0.5_0.7_1"] = np.histogram(
        a[:, 1], [0, 0.1, 0.3, 0.5, 0.7, 1.01]
    )[0].tolist()
    out["fp_range_hist_0_5_10_15_20_25_inf"] = np.histogram(a[~tp, 2], [0, 5, 10, 15, 20, 25, 1e9])[
        0
    ].tolist()
    out["tp_range_hist_0_5_10_15_20_25_inf"] = np.histogram(a[tp, 2], [0, 5, 10, 15, 20, 25, 1e9])[
        0
    ].tolist()
    return out


def calibrate_hull(root: Path, split: str = "train") -> dict:
    """Median width/height ratio of the 2D labels to the projected hull of their 3D labels.

    Only boxes whose hull lies inside the panorama and whose 2D label is not truncated; the
    ratios are ``kalman.hull_scale_2d`` (tracking/box_models.py: ScaledHullModel)."""
    from tracking.box_models import CylindricalBoxModel
    from tracking.io.jrdb.calibration import read_jrdb_calibration
    from tracking.io.jrdb.labels import correspond_2d_3d, read_labels_2d, read_labels_3d
    from tracking.io.jrdb.splits import read_split

    model = CylindricalBoxModel(read_jrdb_calibration(root / "calibration").stitched_camera())
    names = read_split(root, split)
    z, b, trunc = [], [], []
    for name in names:
        l3 = read_labels_3d(root / "labels" / "labels_3d" / f"{name}.json")
        l2 = read_labels_2d(root / "labels" / "labels_2d_stitched" / f"{name}.json")
        for f in sorted(set(l3) & set(l2)):
            pairs = correspond_2d_3d(l2[f], l3[f])
            z.append(l2[f].boxes[pairs[:, 0]])
            b.append(l3[f].boxes[pairs[:, 1]])
            trunc.append(l2[f].truncated[pairs[:, 0]])
    zz, bb, tt = np.concatenate(z), np.concatenate(b), np.concatenate(trunc)
    hull, ok = model.project(bb)
    use = ok & model.inside_image(hull) & ~tt
    r = model.residual(zz, hull)[use]
    hw, hh = (hull[use, 2] - hull[use, 0]), (hull[use, 3] - hull[use, 1])
    su = np.median((hw + r[:, 2] - r[:, 0]) / hw)
    sv = np.median((hh + r[:, 3] - r[:, 1]) / hh)
    return {"split": split, "n_boxes": int(use.sum()), "hull_scale_2d": [round(float(su), 3),
            round(float(sv), 3)], "residual_mean_px": r.mean(axis=0).round(2).tolist()}  # fmt: skip


def calibrate_boxes(root: Path, split: str = "train", frame_stride: int = 5) -> dict:
    """The ``ground.*`` and ``centroid.*`` numbers measured on a split's 3D labels and scans.

    ``ground.z_m``: the median bottom ``z - h / 2`` of the labelled boxes. ``top_offset_m``: the
    median of ``h - (top - z_m)`` over the labels whose column holds a point, ``top`` being the
    highest point in the label box's column (``box_top_z``, as the detection block measures it
    on a detector's box). ``min_height_m`` / ``max_height_m``: the labels' lowest and highest
    height, each widened by three robust standard deviations of that residual, so a real head
    that the beams catch a little low or high is kept. ``centroid.radial_offset_m``: the median,
    over labels holding at least ``MIN_CENTROID_POINTS`` points, of the distance along the
    sensor ray from the centroid of the points inside the label box to its centre. Every
    ``frame_stride``-th labelled frame."""
    from tracking.geometry.boxes import box_point_stats
    from tracking.io.jrdb.labels import read_labels_3d
    from tracking.io.jrdb.splits import read_split
    from tracking.sources.jrdb_folder import JrdbFolderSource

    boxes, tops, cents, counts = [], [], [], []
    for name in read_split(root, split):
        labels = read_labels_3d(root / "labels" / "labels_3d" / f"{name}.json")
        src = JrdbFolderSource(root, name)
        for f in sorted(labels)[::frame_stride]:
            b = labels[f].boxes
            if len(b):
                stats = box_point_stats(src.points_base(f), b)
                boxes.append(b)
                tops.append(stats.top_z)
                cents.append(stats.centroid)
                counts.append(stats.counts)
    where = f"--calibrate-boxes on {root} split '{split}'"
    if not boxes:
        raise SystemExit(f"{where}: no labelled 3D box in any frame (labels/labels_3d)")
    b, top = np.concatenate(boxes), np.concatenate(tops)
    cent, count = np.concatenate(cents), np.concatenate(counts)
    z_m = float(np.median(b[:, 2] - b[:, 5] / 2))
    has = np.isfinite(top)
    many = count >= MIN_CENTROID_POINTS
    if not has.any() or not many.any():
        raise SystemExit(
            f"{where}: of {len(b)} labelled boxes, {int(has.sum())} have a LiDAR point in their "
            f"column and {int(many.sum())} hold {MIN_CENTROID_POINTS} points or more; both "
            "rules need some (are the point clouds there? the source logs each missing scan)"
        )
    resid = b[has, 5] - (top[has] - z_m)
    offset = float(np.median(resid))
    spread = 1.4826 * float(np.median(np.abs(resid - offset)))
    lo, hi = float(b[:, 5].min()) - 3 * spread, float(b[:, 5].max()) + 3 * spread
    ray = cent[many] / np.hypot(cent[many, 0], cent[many, 1])[:, None]
    depth = np.sum((b[many, :2] - cent[many]) * ray, axis=1)
    return {
        "split": split, "n_boxes": len(b), "with_top_point": int(has.sum()),
        "bottom_std_m": round(float(np.std(b[:, 2] - b[:, 5] / 2)), 4),
        "top_residual_robust_std_m": round(spread, 4),
        "with_centroid": int(many.sum()),
        "centroid_depth_robust_std_m": round(
            1.4826 * float(np.median(np.abs(depth - np.median(depth)))), 4),
        "overrides": {"ground.z_m": round(z_m, 3), "ground.top_offset_m": round(offset, 3),
                      "ground.min_height_m": round(lo, 2), "ground.max_height_m": round(hi, 2),
                      "centroid.radial_offset_m": round(float(np.median(depth)), 3)},
    }  # fmt: skip


# labels with fewer LiDAR points than this do not enter the centroid offset's fit (their mean is
# a few returns; the benchmark's jrdb_bench makes boxes under 20 points 2D-only detections anyway)
MIN_CENTROID_POINTS = 20


def calibrate_appearance(
    root: Path, sequences: list[tuple[str, list[FrameInput]]], score_threshold: float
) -> dict:
    """``tracking.appearance_llr`` fit on the saved detections of a labelled split: detections
    scoring ``score_threshold`` or more that overlap a 2D label (IoU >= 0.5, one-to-one) take
    its person id; the fit's tracker overrides use association cost 'sum'."""
    from scipy.optimize import linear_sum_assignment

    from tracking.appearance_llr import (
        LabelledFrame,
        fit_appearance_llr,
        labelled_pair_distances,
    )
    from tracking.geometry.iou import iou2d
    from tracking.io.jrdb.labels import read_labels_2d

    same, other = [], []
    unusable = 0  # frames with detections but no features or no 2D boxes
    for name, frames in sequences:
        labels = read_labels_2d(root / "labels" / "labels_2d_stitched" / f"{name}.json")
        labelled = []
        for fr in threshold_frames(frames, score_threshold):
            d, lab = fr.dets3d, labels.get(fr.frame)
            if lab is None or not len(lab.boxes) or not len(d):
                continue
            if d.features is None or d.boxes2d is None:
                unusable += 1  # no appearance or no 2D box to match a label with
                continue
            bad = ~np.isfinite(d.features).all(axis=1)
            if bad.any():
                raise SystemExit(
                    f"{name}.npz: frame {fr.frame}: field 'features': {int(bad.sum())} rows "
                    "with NaN or inf values; re-dump the detections"
                )
            rows = np.flatnonzero(np.isfinite(d.boxes2d).all(axis=1))
            iou = iou2d(d.boxes2d[rows], np.asarray(lab.boxes, dtype=np.float64))
            r, c = linear_sum_assignment(-iou)
            keep = iou[r, c] >= 0.5
            r, c = rows[r[keep]], c[keep]
            ids = np.asarray(lab.track_id, dtype=np.int64)[c]
            labelled.append(LabelledFrame(fr.frame, ids, d.features[r], d.boxes[r, :2]))
        s, o = labelled_pair_distances(labelled)
        same.append(s)
        other.append(o)
    fit = fit_appearance_llr(np.concatenate(same), np.concatenate(other))
    return {
        **dataclasses.asdict(fit),
        "overrides": fit.overrides(),
        "score_threshold": score_threshold,
        "frames_without_features_or_2d_boxes": unusable,
    }


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--root", type=Path, required=True, help="JRDB-layout data root (splits.json)")
    ap.add_argument("--split", required=True)
    ap.add_argument("--detections", type=Path, required=True, help="folder of <seq>.npz dumps")
    ap.add_argument("--preset", default="jrdb")
    ap.add_argument("--score-threshold", type=float, nargs="*", default=[0.3])
    ap.add_argument("--set", nargs="*", default=[], help="dotted overrides key=value")
    ap.add_argument("--grid", nargs="*", default=[], help="key=v1,v2,... one run per value")
    ap.add_argument("--variants", action="store_true", help="the demo's variants and ablations")
    ap.add_argument("--diagnose", action="store_true")
    ap.add_argument(
        "--bundle", type=Path, default=None,
        help="the bundle that made the detections: its appearance fit, for a preset with "
        "association.appearance_calibration=bundle (jrdb_bench)",
    )  # fmt: skip
    ap.add_argument(
        "--calibrate-appearance", action="store_true",
        help="print the appearance cost's LLR fit (tracking/appearance_llr.py) on the split's "
        "labelled detections (score >= the first --score-threshold), then exit",
    )  # fmt: skip
    ap.add_argument(
        "--calibrate-hull", action="store_true",
        help="print kalman.hull_scale_2d measured on the train split's labels, then exit",
    )  # fmt: skip
    ap.add_argument(
        "--calibrate-boxes", action="store_true",
        help="print the ground.* and centroid.* overrides measured on the train split's labels "
        "and scans (tracking/ground.py, tracking/centroid.py), then exit",
    )  # fmt: skip
    args = ap.parse_args()

    import torch

    from tracking.io.jrdb.calibration import read_jrdb_calibration

    torch.set_num_threads(1)
    if args.calibrate_hull:
        print(json.dumps({"calibrate_hull": calibrate_hull(args.root)}), flush=True)
        return
    if args.calibrate_boxes:
        print(json.dumps({"calibrate_boxes": calibrate_boxes(args.root)}), flush=True)
        return
    sequences = load_sequences(args.detections)
    if args.calibrate_appearance:
        fit = calibrate_appearance(args.root, sequences, args.score_threshold[0])
        print(json.dumps({"calibrate_appearance": fit}), flush=True)
        return
    if args.diagnose:
        print(json.dumps({"diagnose": diagnose(args.root, sequences)}), flush=True)
    camera = read_jrdb_calibration(args.root / "calibration").stitched_camera()
    base = parse_overrides(args.set)
    runs: list[tuple[str, dict]] = []
    if args.variants:
        runs = [(name, {**base, **ov}) for name, ov in VARIANTS.items()]
    elif args.grid:
        for g in args.grid:
            key, _, values = g.partition("=")
            for v in yaml.safe_load(f"[{values}]"):
                runs.append((f"{key}={v}", {**base, key: v}))
    else:
        runs = [("run", base)]
    for thr in args.score_threshold:
        for name, ov in runs:
            scores = run_and_score(
                args.root, args.split, sequences, camera, args.preset, ov, thr, args.bundle
            )
            line = {"name": name, "split": args.split, "preset": args.preset,
                    "score_threshold": thr, "overrides": ov, **scores}  # fmt: skip
            print(json.dumps(line), flush=True)


if __name__ == "__main__":
    main()
