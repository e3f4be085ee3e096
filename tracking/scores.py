"""Detector score calibration: raw detector scores -> the rank (quantile) of the detector's own
score distribution, so score rules do not depend on one detector's score scale.

PointRCNN scores are unbounded logits (about -0.85 .. 16 on KITTI), PV-RCNN's are in [0, 1]:
a rule ``birth_min_score: 1.0`` keeps most PointRCNN boxes and no PV-RCNN box at all. A
``ScoreCalibration`` holds the raw scores of one detector (and class) at the quantile levels
``0, 1/K, ..., 1`` of its detections (fitted on the train split, no labels needed) and maps a raw
score ``s`` to ``c(s) = #{j >= 1 : q_j <= s} / K`` in [0, 1]: the fraction of the fitted
detections the score reaches, on a grid of K steps.

``c`` depends on ranks only: for any strictly increasing ``g``, the calibration fitted on
``g(scores)`` maps ``g(s)`` to exactly ``c(s)`` (the knots are order statistics, ``g`` keeps
their order). So a preset's score rules (``lifecycle.birth_min_score``,
``lifecycle.min_det_score``, ``output.min_mean_score``) written in calibrated units mean the same
on every detector, given each detector's own fit.

Frames: scores only. Types: float64 arrays.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from tracking.config import ConfigError, ScoresConfig

log = logging.getLogger(__name__)

DEFAULT_LEVELS = 100  # K: 101 knots, calibrated scores on a 0.01 grid

# a run's scores are "off this detector's scale" when more than this fraction of them lies outside
# the fitted range, or when they cover less than this calibrated width between their 5% and 95%
# quantiles (a [0, 1] PV-RCNN run under PointRCNN's table: about 0.06)
OUT_OF_RANGE_FRACTION = 0.02
# a score counts as outside the fitted range only beyond this fraction of the range's width past
# either end: probabilities saturate near 1, and a sequence's most confident boxes can lie a
# hair above the fit's maximum (the benchmark YOLO: 0.99998 over a fitted 0.99996)
RANGE_TOLERANCE = 0.01
MIN_CALIBRATED_SPREAD = 0.15
MIN_DETECTIONS_TO_CHECK = 50
# fewer scores than that (a short clip, a sparse scene) are checked for range only, from this many
# on, and called off the scale only when most of them lie outside it: a 5-95% spread is noise on
# a handful of boxes, a detector in other units is not
MIN_DETECTIONS_TO_CHECK_RANGE = 10
FEW_OUT_OF_RANGE_FRACTION = 0.5


def fit_quantiles(scores: np.ndarray, levels: int = DEFAULT_LEVELS) -> np.ndarray:
    """(levels + 1,) raw scores at the quantile levels 0, 1/levels, ..., 1: order statistics of
    ``scores`` (numpy's 'inverted_cdf': every knot is one of the given scores)."""
    s = np.asarray(scores, dtype=np.float64).reshape(-1)
    if levels < 1:
        raise ValueError(f"levels must be >= 1, got {levels}")
    if not len(s):
        raise ValueError("cannot fit a score calibration on zero detections")
    if not np.isfinite(s).all():
        bad = int(np.flatnonzero(~np.isfinite(s))[0])
        raise ValueError(f"score {s[bad]} at row {bad} is not finite")
    return np.quantile(s, np.linspace(0.0, 1.0, levels + 1), method="inverted_cdf")


@dataclass
class ScoreCalibration:
    """Raw score -> calibrated rank in [0, 1] for one detector and class (see the module doc)."""

    detector: str
    quantiles: np.ndarray  # (K + 1,) raw scores at levels j / K, non-decreasing
    where: str = ""  # for messages: the preset / class it belongs to
    _warned: bool = False

    def __post_init__(self) -> None:
        q = np.asarray(self.quantiles, dtype=np.float64).reshape(-1)
        if len(q) < 2:
            raise ConfigError(f"{self.where}: scores.quantiles needs at least 2 values")
        if not np.isfinite(q).all() or (np.diff(q) < 0).any():
            raise ConfigError(f"{self.where}: scores.quantiles must be finite and non-decreasing")
        self.quantiles = q

    @staticmethod
    def fit(scores: np.ndarray, detector: str, levels: int = DEFAULT_LEVELS) -> ScoreCalibration:
        return ScoreCalibration(detector, fit_quantiles(scores, levels))

    @staticmethod
    def from_config(cfg: ScoresConfig, where: str = "scores") -> ScoreCalibration | None:
        """None where the config names no quantiles (raw scores are used as they are)."""
        if not cfg.quantiles:
            return None
        return ScoreCalibration(cfg.detector, np.asarray(cfg.quantiles, float), where)

    def to_config(self) -> ScoresConfig:
        return ScoresConfig(detector=self.detector, quantiles=[float(v) for v in self.quantiles])

    @property
    def levels(self) -> int:
        return len(self.quantiles) - 1

    @property
    def raw_range(self) -> tuple[float, float]:
        return float(self.quantiles[0]), float(self.quantiles[-1])

    def __call__(self, raw: np.ndarray) -> np.ndarray:
        """Calibrated scores (same shape) in {0, 1/K, ..., 1}."""
        s = np.asarray(raw, dtype=np.float64)
        return np.searchsorted(self.quantiles[1:], s, side="right") / self.levels

    def off_scale(self, raw: np.ndarray) -> str | None:
        """Why ``raw`` does not look like this detector's scores (None if it does). From
        ``MIN_DETECTIONS_TO_CHECK`` scores on: more than ``OUT_OF_RANGE_FRACTION`` outside the
        fitted range, or a calibrated 5-95% spread under ``MIN_CALIBRATED_SPREAD``. From
        ``MIN_DETECTIONS_TO_CHECK_RANGE`` on, fewer: more than ``FEW_OUT_OF_RANGE_FRACTION``
        outside the range. Fewer still: never off the scale (None)."""
        s = np.asarray(raw, dtype=np.float64).reshape(-1)
        s = s[np.isfinite(s)]
        if len(s) < MIN_DETECTIONS_TO_CHECK_RANGE:
            return None
        few = len(s) < MIN_DETECTIONS_TO_CHECK
        lo, hi = self.raw_range
        tol = RANGE_TOLERANCE * (hi - lo)
        out = float(np.mean((s < lo - tol) | (s > hi + tol)))
        if out > (FEW_OUT_OF_RANGE_FRACTION if few else OUT_OF_RANGE_FRACTION):
            why = f"{100 * out:.1f}% of them lie outside its fitted range"
        elif few:  # too few for a spread
            return None
        else:
            c5, c95 = self(np.quantile(s, [0.05, 0.95]))
            if c95 - c5 >= MIN_CALIBRATED_SPREAD:
                return None
            why = (
                f"their 5-95% quantiles cover only {c95 - c5:.2f} of its calibrated range "
                f"(< {MIN_CALIBRATED_SPREAD})"
            )
        return (
            f"{len(s)} detection scores in [{s.min():.4g}, {s.max():.4g}] (median "
            f"{np.median(s):.4g}) do not match detector {self.detector!r} "
            f"(fitted range [{lo:.4g}, {hi:.4g}], median {np.median(self.quantiles):.4g}): {why}"
        )

    def check(self, raw: np.ndarray, what: str) -> bool:
        """Warn (once per calibration) if ``raw`` is off this detector's scale; True if it is."""
        why = self.off_scale(raw)
        if why is None:
            return False
        if not self._warned:
            self._warned = True
            log.warning(
                "SCORE SCALE MISMATCH in %s (%s): %s. The score rules of this preset are "
                "expressed in this detector's quantiles and will keep the wrong boxes; fit a "
                "calibration for your detector (jrmot-track kitti or npz --fit-scores) and "
                "pass it with --scores.",
                what,
                self.where or "preset",
                why,
            )
        return True


def fit_calibrations(
    scores_by_class: Mapping[str, Iterable[np.ndarray]], detector: str, levels: int = DEFAULT_LEVELS
) -> dict[str, ScoreCalibration]:
    """One calibration per class from the score arrays of its detection files."""
    out = {}
    for cls, parts in scores_by_class.items():
        arrays = [np.asarray(p, dtype=np.float64).reshape(-1) for p in parts]
        allscores = np.concatenate(arrays) if arrays else np.zeros(0)
        if not len(allscores):
            raise ValueError(f"class {cls}: no detections to fit a score calibration on")
        out[cls] = ScoreCalibration.fit(allscores, detector, levels)
        out[cls].where = cls
    return out


def calibrations_to_yaml(cals: dict[str, ScoreCalibration]) -> str:
    """``{class: {detector, quantiles}}`` YAML (``jrmot-track kitti --scores`` reads it)."""
    lines = ["# jrmot score calibration: raw score at quantile levels 0, 1/K, ..., 1"]
    for cls, cal in cals.items():
        lo, hi = cal.raw_range
        lines.append(f"{cls}:  # {len(cal.quantiles)} knots, range [{lo:.6g}, {hi:.6g}]")
        lines.append(f"  detector: {cal.detector}")
        lines.append("  quantiles: " + flow_list(cal.quantiles, indent=4))
    return "\n".join(lines) + "\n"


def flow_list(values: Iterable[float], indent: int = 4, per_line: int = 10) -> str:
    """A YAML flow list that round-trips floats exactly (repr), ``per_line`` values a line."""
    v = [repr(float(x)) for x in values]
    rows = [", ".join(v[i : i + per_line]) for i in range(0, len(v), per_line)]
    pad = " " * indent
    return "[\n" + ",\n".join(pad + r for r in rows) + ",\n" + pad[:-2] + "]"


# the class key of a JRDB-path calibration file (one class: people), as KITTI names it
JRDB_CLASS = "Pedestrian"


def read_calibrations(path: Path | str, classes: Iterable[str]) -> dict[str, ScoresConfig]:
    """The ``scores`` section of each class in ``classes`` from a calibration YAML
    (``calibrations_to_yaml``); ConfigError naming the file when it cannot be read, lacks a class
    (all missing ones listed) or holds a table that is not a valid fit (naming the class)."""
    from tracking.config import TrackerConfig

    p, wanted = Path(path), list(classes)
    try:
        data = yaml.safe_load(p.read_text(encoding="utf-8")) or {}
    except (OSError, yaml.YAMLError) as e:
        raise ConfigError(f"{p}: cannot read the score calibration: {e}") from e
    missing = [c for c in wanted if not isinstance(data, dict) or not isinstance(data.get(c), dict)]
    if missing:
        raise ConfigError(f"{p}: no score calibration for class(es) {missing}")
    out = {c: TrackerConfig.from_dict({"scores": data[c]}, f"{p}:{c}").scores for c in wanted}
    for c, sc in out.items():
        ScoreCalibration.from_config(sc, f"{p}:{c}")  # a valid table, or ConfigError
    return out


def calibration_overrides(path: Path | str, cls: str = JRDB_CLASS) -> dict[str, Any]:
    """``{'scores.detector': ..., 'scores.quantiles': [...]}`` of ``cls`` from a calibration
    YAML (``read_calibrations``), for ``TrackerConfig.override``."""
    sc = read_calibrations(path, [cls])[cls]
    return {"scores.detector": sc.detector, "scores.quantiles": list(sc.quantiles)}
