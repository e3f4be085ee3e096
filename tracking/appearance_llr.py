"""The appearance cost as a log-likelihood ratio, fitted on labelled detections.

JPDA pair costs are negative log-likelihoods; the squared feature distance d2 of a track and a
detection is evidence for "same person" against "another person close by" with the log ratio
``LLR(d2) = log p(d2 | same) - log p(d2 | other)``. Measured on the benchmark's fused features,
LLR is close to a line in d2 where both densities are supported, so association cost ``'sum'``
adds ``-LLR ~ (d2 - offset) / temperature`` to the IoU cost (``AssociationConfig``): ``offset``
is the distance at which a feature says nothing, ``temperature`` the distance per unit of
evidence. ``fit_appearance_llr`` fits the line on histograms of distances of labelled pairs
(``labelled_pair_distances``); ``scripts/tune_jrdb.py --calibrate-appearance`` runs both on saved
detections of a labelled split.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.stats import rankdata

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class AppearanceLLR:
    """``-LLR(d2) ~ (d2 - offset) / temperature``, from ``n_same`` / ``n_other`` labelled pairs;
    ``auc``: the probability that a same-person pair is nearer than an other-person pair."""

    temperature: float
    offset: float
    n_same: int
    n_other: int
    auc: float

    def overrides(self) -> dict[str, object]:
        """Tracker overrides (``TrackerConfig.override``) that use this fit."""
        return {
            "association.cost": "sum",
            "association.appearance_temperature": round(self.temperature, 4),
            "association.appearance_offset": round(self.offset, 4),
        }


def pair_auc(same: FloatArray, other: FloatArray) -> float:
    """P(a same-person distance < an other-person distance), ties counted half (Mann-Whitney)."""
    ranks = rankdata(np.concatenate([same, other]))  # ties share their mean rank
    n1, n2 = len(same), len(other)
    u = ranks[:n1].sum() - n1 * (n1 + 1) / 2  # pairs where same > other, plus half the ties
    return float(1.0 - u / (n1 * n2))


def fit_appearance_llr(
    same: Sequence[float] | FloatArray,
    other: Sequence[float] | FloatArray,
    edges: FloatArray | None = None,
    min_density: float = 0.02,
) -> AppearanceLLR:
    """Fit ``-LLR(d2) = (d2 - offset) / temperature`` to squared distances of same-person pairs
    (``same``) and other-person pairs (``other``).

    Both samples are binned on ``edges`` (default 40 bins over [0, 4], unit-length features);
    bins where both densities exceed ``min_density`` give ``log(p_same / p_other)``, fitted by
    least squares weighted by the smaller density. ValueError when either sample is empty, fewer
    than 3 bins are supported, or the fitted line does not fall with distance (no evidence)."""
    s = np.asarray(same, dtype=np.float64).ravel()
    o = np.asarray(other, dtype=np.float64).ravel()
    if not len(s) or not len(o):
        raise ValueError(f"appearance LLR: {len(s)} same and {len(o)} other pairs; need both")
    if not (np.isfinite(s).all() and np.isfinite(o).all()):
        raise ValueError("appearance LLR: non-finite distances")
    edges = np.linspace(0.0, 4.0, 41) if edges is None else np.asarray(edges, dtype=np.float64)
    centres = 0.5 * (edges[1:] + edges[:-1])
    p_same = np.histogram(s, edges, density=True)[0]
    p_other = np.histogram(o, edges, density=True)[0]
    ok = (p_same > min_density) & (p_other > min_density)
    if ok.sum() < 3:
        raise ValueError(f"appearance LLR: {int(ok.sum())} bins hold both samples; need 3")
    llr = np.log(p_same[ok] / p_other[ok])
    w = np.sqrt(np.minimum(p_same[ok], p_other[ok]))
    design = np.stack([centres[ok], np.ones(int(ok.sum()))], axis=1)
    slope, intercept = np.linalg.lstsq(design * w[:, None], llr * w, rcond=None)[0]
    if not slope < 0:
        raise ValueError(f"appearance LLR: slope {slope:.3g} >= 0, features carry no evidence")
    return AppearanceLLR(
        temperature=float(-1.0 / slope),
        offset=float(-intercept / slope),
        n_same=len(s),
        n_other=len(o),
        auc=pair_auc(s, o),
    )


@dataclass(frozen=True)
class LabelledFrame:
    """One frame's detections that matched a labelled person: ids (N,) the person's label id,
    features (N, F) as the tracker sees them, xy (N, 2) ground-frame positions (metres)."""

    frame: int
    ids: NDArray[np.int64]
    features: NDArray[np.floating]
    xy: FloatArray


def labelled_pair_distances(
    frames: Sequence[LabelledFrame],
    gaps: Sequence[int] = (1, 5, 10),
    radius_m: float | None = 2.0,
    stride: int = 3,
) -> tuple[FloatArray, FloatArray]:
    """Squared feature distances of detection pairs ``gap`` frames apart (every ``stride``-th
    start frame of one sequence): (same person, another person within ``radius_m``). The
    others are the people an association could confuse; far ones the gate already separates.
    ``radius_m`` None: every other person of the frame counts (``xy`` is then not read)."""
    by_frame = {f.frame: f for f in frames}
    same: list[FloatArray] = []
    other: list[FloatArray] = []
    for start in sorted(by_frame)[::stride]:
        a = by_frame[start]
        fa = np.asarray(a.features, dtype=np.float64)
        for gap in gaps:
            b = by_frame.get(start + gap)
            if b is None or not len(a.ids) or not len(b.ids):
                continue
            fb = np.asarray(b.features, dtype=np.float64)
            d2 = ((fa[:, None, :] - fb[None, :, :]) ** 2).sum(-1)
            if radius_m is None:
                near = np.ones(d2.shape, dtype=bool)
            else:
                near = np.linalg.norm(a.xy[:, None, :] - b.xy[None, :, :], axis=-1) < radius_m
            is_same = a.ids[:, None] == b.ids[None, :]
            same.append(d2[is_same])
            other.append(d2[~is_same & near])
    empty = np.zeros(0)
    return (np.concatenate(same) if same else empty, np.concatenate(other) if other else empty)


def sequence_pair_distances(
    features: NDArray[np.floating],
    ids: NDArray[np.integer],
    frames: NDArray[np.integer],
    sequences: NDArray[np.integer],
    gaps: Sequence[int] = (1, 2, 3),
) -> tuple[FloatArray, FloatArray]:
    """``labelled_pair_distances`` over rows of labelled boxes without positions, one row per
    box: features (N, F) unit rows, ids (N,) person labels, frames (N,) frame numbers (any
    increasing code within a sequence; ``gaps`` count in its units), sequences (N,) codes.
    Pairs never cross sequences; every start frame is used and every other person is a
    negative (no ``radius_m``)."""
    f = np.asarray(features, dtype=np.float64)
    ids, frames, sequences = (np.asarray(a).reshape(-1) for a in (ids, frames, sequences))
    if not (len(f) == len(ids) == len(frames) == len(sequences)):
        raise ValueError(
            f"sequence_pair_distances: {len(f)} feature rows, {len(ids)} ids, {len(frames)} "
            f"frames, {len(sequences)} sequences; need one of each per box"
        )
    same: list[FloatArray] = []
    other: list[FloatArray] = []
    no_xy = np.zeros((0, 2))
    for seq in np.unique(sequences):
        rows = np.nonzero(sequences == seq)[0]
        labelled = [
            LabelledFrame(int(t), ids[rows[m]].astype(np.int64), f[rows[m]], no_xy)
            for t in np.unique(frames[rows])
            for m in [frames[rows] == t]
        ]
        s, o = labelled_pair_distances(labelled, gaps, radius_m=None, stride=1)
        same.append(s)
        other.append(o)
    empty = np.zeros(0)
    return (np.concatenate(same) if same else empty, np.concatenate(other) if other else empty)
