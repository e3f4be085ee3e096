"""The appearance LLR fit (tracking/appearance_llr.py) against closed forms and slow loops."""

from __future__ import annotations

import numpy as np
import pytest

from tracking.appearance_llr import (
    LabelledFrame,
    fit_appearance_llr,
    labelled_pair_distances,
    pair_auc,
)


def test_fit_recovers_the_line_of_two_equal_variance_gaussians():
    """d2 ~ N(0.8, 0.2^2) same, N(1.6, 0.2^2) other: LLR(x) = (mu1 - mu2)(2x - mu1 - mu2) /
    (2 sigma^2) exactly, a line through x = 1.2 with slope -20, i.e. temperature 0.05."""
    rng = np.random.default_rng(0)
    same = rng.normal(0.8, 0.2, 400_000)
    other = rng.normal(1.6, 0.2, 400_000)
    fit = fit_appearance_llr(same, other, edges=np.linspace(0, 3, 61))
    assert fit.offset == pytest.approx(1.2, abs=0.01)
    assert fit.temperature == pytest.approx(0.05, rel=0.05)
    assert (fit.n_same, fit.n_other) == (400_000, 400_000)
    # AUC of two Gaussians 4 sigma / sqrt(2) apart: Phi(0.8 / (0.2 sqrt 2)) = Phi(2.828)
    assert fit.auc == pytest.approx(0.99766, abs=5e-4)
    assert fit.overrides() == {
        "association.cost": "sum",
        "association.appearance_temperature": round(fit.temperature, 4),
        "association.appearance_offset": round(fit.offset, 4),
    }


def test_fit_refuses_samples_without_evidence():
    rng = np.random.default_rng(1)
    x = rng.normal(1.0, 0.2, 10_000)
    with pytest.raises(ValueError, match="same and"):
        fit_appearance_llr(x, [])
    with pytest.raises(ValueError, match="non-finite"):
        fit_appearance_llr(np.r_[x, np.nan], x)
    with pytest.raises(ValueError, match="bins hold both"):
        fit_appearance_llr(rng.normal(0.5, 0.01, 1000), rng.normal(3.5, 0.01, 1000))
    with pytest.raises(ValueError, match="no evidence"):  # nearer for other people
        fit_appearance_llr(rng.normal(1.6, 0.2, 10_000), rng.normal(0.8, 0.2, 10_000))


def test_pair_auc_equals_the_count_over_all_pairs():
    rng = np.random.default_rng(2)
    same = rng.integers(0, 6, 40).astype(float)  # ties on purpose
    other = rng.integers(2, 9, 55).astype(float)
    slow = np.mean([[1.0 if s < o else 0.5 if s == o else 0.0 for o in other] for s in same])
    assert pair_auc(same, other) == pytest.approx(slow, abs=1e-12)


def test_pair_distances_equal_loops():
    rng = np.random.default_rng(3)
    frames = []
    for f in range(12):
        n = int(rng.integers(0, 5))
        frames.append(
            LabelledFrame(
                f,
                rng.integers(0, 4, n),
                rng.normal(size=(n, 3)),
                rng.uniform(0, 3, (n, 2)),
            )
        )
    same, other = labelled_pair_distances(frames, gaps=(1, 2), radius_m=1.5, stride=2)
    want_same, want_other = [], []
    for a in frames[::2]:
        for gap in (1, 2):
            b = next((x for x in frames if x.frame == a.frame + gap), None)
            if b is None:
                continue
            for i in range(len(a.ids)):
                for j in range(len(b.ids)):
                    d2 = float(((a.features[i] - b.features[j]) ** 2).sum())
                    if a.ids[i] == b.ids[j]:
                        want_same.append(d2)
                    elif np.linalg.norm(a.xy[i] - b.xy[j]) < 1.5:
                        want_other.append(d2)
    np.testing.assert_allclose(same, want_same)
    np.testing.assert_allclose(other, want_other)
    assert len(want_same) and len(want_other)
