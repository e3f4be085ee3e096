"""The appearance cost's calibration, fitted where the features are trained and shipped with them.

The tracker's association cost ``'sum'`` reads a squared feature distance as a log-likelihood
ratio with two numbers, ``appearance_temperature`` and ``appearance_offset``
(``tracking/appearance_llr.py``). They belong to the features, not to the tracker: a retrained
re-id, F-PointNet or fusion MLP moves them. So the fusion recipe fits them on its val split at
every validation (``llr_metrics``, one fit per feature the tracker can use: fused, re-id alone,
F-PointNet alone), the fit of the kept checkpoint travels in the bundle's manifest as metrics
``val/llr_{temperature,offset,auc}{suffix}``, and a preset with
``association.appearance_calibration: bundle`` takes them from there
(``calibrated_overrides``).

The val split holds labelled boxes (not detections) without positions, so the pairs are: same
person 1-3 cached frames apart against every other person of the sequence at that gap. Measured
on the benchmark's bundles (docs/benchmark.md) this fit moves val HOTA by -0.6 to +0.3 against a
fit on saved detections with near-by negatives.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tracking.appearance_llr import fit_appearance_llr, sequence_pair_distances
from tracking.config import ConfigError, TrackerConfig, load_preset

log = logging.getLogger(__name__)

# the feature the tracker uses (DetectionBlock.appearance) -> the suffix of its fit's metrics
APPEARANCE_SUFFIX = {"fused": "", "reid": "_2d", "f3d": "_3d"}
LLR_FIELDS = ("temperature", "offset", "auc")
FUSION_ENTRY = "fusion"  # the bundle entry whose metrics carry the fits


def llr_metric(field: str, suffix: str) -> str:
    """The manifest metric name of one number of a fit: ``val/llr_offset_2d``."""
    return f"val/llr_{field}{suffix}"


def llr_metrics(
    features: NDArray[np.floating],
    ids: NDArray[np.integer],
    frames: NDArray[np.integer],
    sequences: NDArray[np.integer],
    suffix: str = "",
    gaps: tuple[int, ...] = (1, 2, 3),
) -> dict[str, float]:
    """The fit of unit feature rows (N, F) of labelled boxes as metrics (``llr_metric`` names);
    frames (N,) increasing within each sequence, ``gaps`` in its units. Empty with a warning
    when the rows hold too little evidence (a tiny val split): no fit rather than a wrong one."""
    same, other = sequence_pair_distances(features, ids, frames, sequences, gaps)
    try:
        fit = fit_appearance_llr(same, other)
    except ValueError as err:
        log.warning("appearance LLR%s not fitted on %d val rows: %s", suffix, len(ids), err)
        return {}
    values = {"temperature": fit.temperature, "offset": fit.offset, "auc": fit.auc}
    return {llr_metric(k, suffix): float(v) for k, v in values.items()}


def bundle_appearance_fit(
    bundle_dir: str | os.PathLike[str], appearance: str = "fused"
) -> dict[str, float]:
    """``{"temperature", "offset", "auc"}`` of ``appearance``'s fit in the bundle's manifest;
    ConfigError naming the manifest, entry and metric when it is not there."""
    from models.bundle import MANIFEST_NAME, read_manifest

    if appearance not in APPEARANCE_SUFFIX:
        raise ConfigError(f"appearance {appearance!r}: expected one of {list(APPEARANCE_SUFFIX)}")
    entries = read_manifest(bundle_dir)  # metrics only: the weights need no reading here
    manifest = Path(bundle_dir) / MANIFEST_NAME
    if FUSION_ENTRY not in entries:
        raise ConfigError(
            f"{manifest}: no '{FUSION_ENTRY}' entry, so no appearance fit for "
            "association.appearance_calibration=bundle (set it to 'preset')"
        )
    metrics = entries[FUSION_ENTRY].metrics
    suffix = APPEARANCE_SUFFIX[appearance]
    missing = [llr_metric(k, suffix) for k in LLR_FIELDS if llr_metric(k, suffix) not in metrics]
    if missing:
        raise ConfigError(
            f"{manifest}: entry '{FUSION_ENTRY}' has no metric {missing[0]} (the {appearance} "
            "feature's appearance fit; fusion models trained before 2026-12-24 lack it): retrain "
            "the fusion recipe, or set association.appearance_calibration=preset"
        )
    return {k: float(metrics[llr_metric(k, suffix)]) for k in LLR_FIELDS}


def calibrated_overrides(
    config: TrackerConfig,
    overrides: Mapping[str, Any] | None,
    bundle_dir: str | os.PathLike[str] | None,
    appearance: str = "fused",
) -> dict[str, Any]:
    """``overrides`` with the bundle's appearance fit underneath them when ``config`` (the preset
    with ``overrides`` applied) says ``association.appearance_calibration: bundle``; the
    overrides themselves win, so a sweep can still set the numbers. Unchanged otherwise."""
    out = dict(overrides or {})
    if config.association.appearance_calibration != "bundle":
        return out
    if bundle_dir is None:
        raise ConfigError(
            "association.appearance_calibration=bundle takes the appearance fit from a bundle: "
            "pass the bundle the detections came from (--bundle), or set it to 'preset'"
        )
    fit = bundle_appearance_fit(bundle_dir, appearance)
    log.info(
        "appearance cost from %s (%s feature, val AUC %.3f): temperature %.4g, offset %.4g",
        bundle_dir, appearance, fit["auc"], fit["temperature"], fit["offset"],
    )  # fmt: skip
    return {
        "association.appearance_temperature": fit["temperature"],
        "association.appearance_offset": fit["offset"],
        **out,
    }


def calibrated_preset(
    preset: str | os.PathLike[str],
    overrides: Mapping[str, Any] | None,
    bundle_dir: str | os.PathLike[str] | None,
    appearance: str = "fused",
) -> tuple[TrackerConfig, dict[str, Any]]:
    """``preset`` (a name or YAML path) with ``overrides`` and, where it asks for it, the
    bundle's appearance fit beneath them (``calibrated_overrides``): the config and the
    overrides that build it."""
    given = dict(overrides or {})
    cfg = load_preset(preset).override(given)
    out = calibrated_overrides(cfg, given, bundle_dir, appearance)
    return cfg.override({k: v for k, v in out.items() if k not in given}), out
