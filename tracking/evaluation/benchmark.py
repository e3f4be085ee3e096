"""Whole-benchmark entry points: folders of files in, metrics per class out."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from tracking.evaluation.kitti import (
    MODES,
    ClassSequence,
    KittiRules,
    apply_rules,
    class_sequence,
    read_kitti_rows,
)
from tracking.evaluation.sequence import SequenceData
from tracking.evaluation.summary import evaluate_sequences
from tracking.io.kitti import read_seqmap

# AB3DMOT's 3D protocol: 3D IoU 0.25 for a match (and for the distractor matching).
KITTI3D_IOU = 0.25


@dataclass(frozen=True)
class SeqInfo:
    name: str
    n_frames: int


def read_sequences(seqmap: str | Path) -> list[SeqInfo]:
    return [SeqInfo(e.name, e.n_frames) for e in read_seqmap(seqmap)]


def label_dir(gt_dir: str | Path) -> Path:
    """``gt_dir/label_02`` when it exists, else ``gt_dir`` itself."""
    p = Path(gt_dir)
    return p / "label_02" if (p / "label_02").is_dir() else p


def load_kitti_classes(
    gt_dir: str | Path,
    results_dir: str | Path,
    seqmap: str | Path,
    classes: Sequence[str],
    mode: str,
    rules: KittiRules,
) -> dict[str, list[ClassSequence]]:
    """Read every sequence once and build the per-class frame inputs."""
    if mode not in MODES:
        raise ValueError(f"mode '{mode}' is not a KITTI mode (choose from {MODES})")
    labels, results = label_dir(gt_dir), Path(results_dir)
    out: dict[str, list[ClassSequence]] = {c: [] for c in classes}
    for info in read_sequences(seqmap):
        gt = read_kitti_rows(labels / f"{info.name}.txt", info.n_frames)
        res_path = results / f"{info.name}.txt"
        if not res_path.is_file():
            raise FileNotFoundError(f"result file for sequence {info.name} not found: {res_path}")
        trk = read_kitti_rows(res_path, info.n_frames)
        for c in classes:
            out[c].append(class_sequence(info.name, gt, trk, c, info.n_frames, mode, rules))
    return out


def kitti_rules(mode: str, threshold: float | None = None) -> KittiRules:
    """The protocol's rules; ``threshold`` replaces its match threshold (0.5 2D, 0.25 3D)."""
    default = KITTI3D_IOU if mode == "kitti3d" else 0.5
    return KittiRules(match_threshold=default if threshold is None else threshold)


def kitti_scored_sequences(
    per_class: dict[str, list[ClassSequence]], rules: KittiRules
) -> dict[str, list[SequenceData]]:
    """The scored sequences of every class (after the protocol's filtering)."""
    return {c: [apply_rules(s, rules) for s in seqs] for c, seqs in per_class.items()}


def evaluate_kitti(
    gt_dir: str | Path,
    results_dir: str | Path,
    seqmap: str | Path,
    classes: Sequence[str] = ("car", "pedestrian"),
    mode: str = "kitti2d",
    threshold: float | None = None,
    iou: str = "3d",
) -> dict[str, dict[str, float]]:
    """Metrics per class on a KITTI tracking layout.

    ``gt_dir`` holds ``label_02/`` (or is it), ``results_dir`` holds ``SSSS.txt`` per sequence of
    ``seqmap``. ``mode="kitti2d"``: CLEAR-MOT, HOTA and identity with TrackEval's KITTI 2D rules
    and 2D IoU (0.5 for CLEAR and identity); ``"kitti3d"``: everything AB3DMOT's evaluator
    prints (sAMOTA, AMOTA, AMOTP, MOTA, ...; ``ab3dmot.py``), with ``iou`` "3d" (threshold 0.25)
    or "2d" (0.5). ``threshold`` overrides the match threshold. Values in percent, counts as int.
    """
    classes = [c.lower() for c in classes]
    if mode == "kitti3d":
        from tracking.evaluation.ab3dmot import evaluate_ab3dmot, kitti3d_metrics

        results = evaluate_ab3dmot(gt_dir, results_dir, seqmap, classes, threshold, iou)
        return {c: kitti3d_metrics(r) for c, r in results.items()}
    rules = kitti_rules(mode, threshold)
    per_class = load_kitti_classes(gt_dir, results_dir, seqmap, classes, mode, rules)
    scored = kitti_scored_sequences(per_class, rules)
    out: dict[str, dict[str, float]] = {}
    for c in classes:
        out[c] = evaluate_sequences(scored[c], rules.match_threshold, rules.match_threshold)
    return out
