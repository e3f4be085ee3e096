"""Score a list of sequences: CLEAR, HOTA and identity metrics combined over the benchmark.

Ratios are reported in percent (as every leaderboard prints them), counts as integers.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from tracking.evaluation.clear import ClearCounts, clear_counts, clear_metrics
from tracking.evaluation.hota import HotaCounts, hota_counts, hota_metrics
from tracking.evaluation.identity import IdentityCounts, identity_counts, identity_metrics
from tracking.evaluation.sequence import SequenceData

# Fields that are counts (reported as int, never scaled to percent).
COUNT_FIELDS = frozenset(
    {"CLR_TP", "CLR_FN", "CLR_FP", "IDSW", "Frag", "MT", "PT", "ML", "IDTP", "IDFN", "IDFP",
     "Dets", "GT_Dets", "IDs", "GT_IDs", "HOTA_TP"}
)  # fmt: skip
# Fields that are already in their own unit (not a ratio to scale).
UNSCALED_FIELDS = frozenset({"FP_per_frame"})


@dataclass(frozen=True)
class Thresholds:
    """Similarity thresholds for a true positive: CLEAR-MOT and identity (HOTA sweeps alpha)."""

    clear: float = 0.5
    identity: float = 0.5


@dataclass
class BenchmarkCounts:
    """Summed counts of every metric family."""

    clear: ClearCounts
    hota: HotaCounts
    identity: IdentityCounts
    dets: int = 0
    gt_dets: int = 0
    ids: int = 0
    gt_ids: int = 0


def count_sequences(
    sequences: Sequence[SequenceData], thresholds: Thresholds = Thresholds()
) -> BenchmarkCounts:
    total = BenchmarkCounts(ClearCounts(), HotaCounts(), IdentityCounts())
    for seq in sequences:
        seq.validated()
        total.clear = total.clear + clear_counts(seq, thresholds.clear)
        total.hota = total.hota + hota_counts(seq)
        total.identity = total.identity + identity_counts(seq, thresholds.identity)
        total.dets += seq.n_tracker_dets
        total.gt_dets += seq.n_gt_dets
        total.ids += seq.n_tracker_ids
        total.gt_ids += seq.n_gt_ids
    return total


def summarise(counts: BenchmarkCounts) -> dict[str, float]:
    """Metric name -> value (percent for ratios, int for counts)."""
    raw: dict[str, float] = {}
    raw.update(hota_metrics(counts.hota))
    raw.update(clear_metrics(counts.clear))
    raw.update(identity_metrics(counts.identity))
    raw.update(
        {"Dets": counts.dets, "GT_Dets": counts.gt_dets, "IDs": counts.ids, "GT_IDs": counts.gt_ids}
    )
    out: dict[str, float] = {}
    for name, value in raw.items():
        if name in COUNT_FIELDS:
            out[name] = int(round(value))
        elif name in UNSCALED_FIELDS:
            out[name] = float(value)
        else:
            out[name] = 100.0 * float(value)
    return out


def evaluate_sequences(
    sequences: Sequence[SequenceData],
    clear_threshold: float = 0.5,
    identity_threshold: float = 0.5,
) -> dict[str, float]:
    """CLEAR-MOT, HOTA and identity metrics of in-memory sequences (one class).

    Each ``SequenceData`` holds per-frame gt ids, tracker ids and a (G, K) similarity matrix
    (2D IoU, 3D IoU, ...) after any benchmark filtering. Returns metric name -> value, ratios in
    percent: HOTA DetA AssA LocA DetRe DetPr AssRe AssPr OWTA, MOTA MOTP MODA sMOTA CLR_Re CLR_Pr
    MTR PTR MLR, IDF1 IDR IDP; counts CLR_TP CLR_FN CLR_FP IDSW Frag MT PT ML IDTP IDFN IDFP.
    """
    counts = count_sequences(sequences, Thresholds(clear_threshold, identity_threshold))
    return summarise(counts)
