"""MOTA, MOTP and ID switches per range of distance from the sensor (the JRMOT paper's figure).

Every box is matched once over the whole sequence (CLEAR, ``clear.py``); then each true positive,
miss and ID switch is counted in the range of its ground-truth box, each false positive in the
range of its tracker box. MOTA of a range = 1 - (FN + FP + IDSW) / gt boxes in that range.
Boxes without a distance or beyond the last edge fall in no range.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from tracking.evaluation.clear import clear_matches
from tracking.evaluation.sequence import EvaluationInputError, SequenceData

DISTANCE_EDGES = (0.0, 5.0, 10.0, 15.0, 20.0, 25.0)


def _bin(distance: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Range index per box, -1 outside every range."""
    idx = np.searchsorted(edges, distance, side="right") - 1
    return np.where(np.isfinite(distance) & (idx >= 0) & (idx < len(edges) - 1), idx, -1)


def distance_breakdown(
    sequences: Sequence[SequenceData],
    threshold: float = 0.5,
    edges: Sequence[float] = DISTANCE_EDGES,
) -> list[dict[str, float | str | None]]:
    """One row per range: range, MOTA and MOTP (percent; None without gt / matches), IDSW,
    CLR_TP, CLR_FN, CLR_FP, GT_Dets."""
    e = np.asarray(edges, dtype=np.float64)
    n = len(e) - 1
    tp, fn, fp, idsw, gt_n = (np.zeros(n, np.int64) for _ in range(5))
    sim_sum = np.zeros(n)
    for seq in sequences:
        seq.validated()
        if seq.gt_distance is None or seq.tracker_distance is None:
            raise EvaluationInputError(
                f"sequence '{seq.name}': field 'gt_distance'/'tracker_distance' is needed "
                "for the distance breakdown"
            )
        matched_gt = [np.zeros(len(g), bool) for g in seq.gt_ids]
        matched_trk = [np.zeros(len(k), bool) for k in seq.tracker_ids]
        for m in clear_matches(seq, threshold):
            b = _bin(np.asarray(seq.gt_distance[m.t])[m.rows], e)
            ok = b >= 0
            np.add.at(tp, b[ok], 1)
            np.add.at(idsw, b[ok & m.is_idsw], 1)
            np.add.at(sim_sum, b[ok], seq.similarity[m.t][m.rows[ok], m.cols[ok]])
            matched_gt[m.t][m.rows] = True
            matched_trk[m.t][m.cols] = True
        for t in range(seq.n_frames):
            gb = _bin(np.asarray(seq.gt_distance[t]), e)
            np.add.at(gt_n, gb[gb >= 0], 1)
            miss = gb[(gb >= 0) & ~matched_gt[t]]
            np.add.at(fn, miss, 1)
            tb = _bin(np.asarray(seq.tracker_distance[t]), e)
            np.add.at(fp, tb[(tb >= 0) & ~matched_trk[t]], 1)
    rows = []
    for i in range(n):
        rows.append(
            {
                "range": f"{e[i]:g}-{e[i + 1]:g}",
                # None (JSON null) where the range holds no ground truth / no match
                "MOTA": 100.0 * (1.0 - (fn[i] + fp[i] + idsw[i]) / gt_n[i]) if gt_n[i] else None,
                "MOTP": 100.0 * sim_sum[i] / tp[i] if tp[i] else None,
                "IDSW": int(idsw[i]),
                "CLR_TP": int(tp[i]),
                "CLR_FN": int(fn[i]),
                "CLR_FP": int(fp[i]),
                "GT_Dets": int(gt_n[i]),
            }
        )
    return rows


def plot_distance_breakdown(rows: Sequence[dict], path: str | Path, title: str = "") -> Path:
    """Write a PNG: MOTA and MOTP bars per range, ID switches on a second axis."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as err:  # matplotlib is an optional (test) dependency
        raise ImportError("the distance plot needs matplotlib (pip install matplotlib)") from err
    labels = [r["range"] for r in rows]
    x = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.bar(x - 0.2, [np.nan if r["MOTA"] is None else r["MOTA"] for r in rows], 0.4)
    ax.bar(x + 0.2, [np.nan if r["MOTP"] is None else r["MOTP"] for r in rows], 0.4)
    ax.set_xticks(x, [f"{s} m" for s in labels])
    ax.set_ylabel("%")
    ax.set_xlabel("distance from the sensor")
    ax2 = ax.twinx()
    ax2.plot(x, [r["IDSW"] for r in rows], "k.-")
    ax2.set_ylabel("ID switches")
    handles: list = [*ax.containers, *ax2.get_lines()]
    ax.legend(handles, ["MOTA", "MOTP", "IDSW"], loc="lower left", fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out
