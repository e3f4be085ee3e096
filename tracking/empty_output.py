"""Why a sequence with 3D detections came out without a single track (never a silent empty file).

A tracker whose score rules are in another detector's units reports nothing, and the runner
would write empty result files and exit 0: a preset tuned for one 2D detector's probabilities
(``jrdb_sample``'s raw rules, or ``jrdb_bench``'s calibrated ones read with the benchmark YOLO's
table) given a detector whose scores all lie under its birth rule starts no track. The runners
call ``no_track_reason`` after each sequence and log what it returns; the KITTI runner has its
own per-class check (``tracking.runners.kitti``).
"""

from __future__ import annotations

from tracking.config import TrackerConfig
from tracking.tracker import TrackerStats


def no_track_reason(
    sequence: str, stats: TrackerStats, cfg: TrackerConfig, reported: int
) -> str | None:
    """None when the sequence reported a track box (``reported`` > 0) or had no well-formed 3D
    detection; else one line naming the sequence, the rules that removed the detections and how
    many each removed."""
    if reported or not stats.rows_3d:
        return None
    lc, oc = cfg.lifecycle, cfg.output
    thin = (
        f", {stats.thin_boxes_to_2d} made 2D-only by lifecycle.min_box_points={lc.min_box_points}"
        if stats.thin_boxes_to_2d
        else ""
    )
    return (
        f"{sequence}: no track reported from {stats.rows_3d} 3D detections in {stats.frames} "
        f"frames: {stats.below_min_det_score} scored under lifecycle.min_det_score="
        f"{lc.min_det_score}{thin}, {stats.births_below_score} outside every track scored under "
        f"lifecycle.birth_min_score={lc.birth_min_score}; {stats.births} tracks started, none "
        f"reported (lifecycle.n_init={lc.n_init}, output.min_mean_score={oc.min_mean_score}). "
        + _scale_hint(cfg)
    )


def _scale_hint(cfg: TrackerConfig) -> str:
    """What the score rules are measured in, and what to do when the detector differs."""
    if cfg.scores.quantiles:
        return (
            f"The score rules are calibrated ranks of detector {cfg.scores.detector!r}; for "
            "another detector fit its own (jrmot-track npz --fit-scores) and pass it with --scores"
        )
    return "Score rules in one detector's raw units may not fit this detector's scores"
