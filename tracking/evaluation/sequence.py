"""The input every metric scores: one sequence as per-frame ids and similarity matrices.

Benchmark rules (which boxes count, distractors, ignore regions) are applied before this point
by a protocol (``kitti.py``, ``jrdb.py``); the metrics see only what is left.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from tracking.geometry.transforms import FloatArray

IntArray = NDArray[np.int64]


class EvaluationInputError(ValueError):
    """Inconsistent evaluation input; the message names the sequence, frame and field."""


@dataclass
class SequenceData:
    """One sequence ready for scoring. T frames.

    gt_ids[t]: (G_t,) int ground-truth track ids of frame t (any integers, unique per frame)
    tracker_ids[t]: (K_t,) int tracker track ids of frame t (unique per frame)
    similarity[t]: (G_t, K_t) float in [0, 1], e.g. 2D or 3D IoU of the boxes
    gt_distance[t], tracker_distance[t]: optional (G_t,) / (K_t,) metres from the sensor, for the
        per-distance breakdown
    tracker_scores[t]: optional (K_t,) confidence, for the score sweeps of the AB3DMOT protocol
    """

    gt_ids: list[IntArray]
    tracker_ids: list[IntArray]
    similarity: list[FloatArray]
    name: str = ""
    gt_distance: list[FloatArray] | None = None
    tracker_distance: list[FloatArray] | None = None
    tracker_scores: list[FloatArray] | None = None
    # contiguous 0..n-1 relabelling of the ids, filled by ``validated``
    gt_index: list[IntArray] = field(default_factory=list, repr=False)
    tracker_index: list[IntArray] = field(default_factory=list, repr=False)
    n_gt_ids: int = 0
    n_tracker_ids: int = 0
    _checked: bool = field(default=False, repr=False)

    @property
    def n_frames(self) -> int:
        return len(self.gt_ids)

    @property
    def n_gt_dets(self) -> int:
        return int(sum(len(g) for g in self.gt_ids))

    @property
    def n_tracker_dets(self) -> int:
        return int(sum(len(k) for k in self.tracker_ids))

    def validated(self) -> SequenceData:
        """Check shapes and per-frame uniqueness, relabel ids to 0..n-1; returns ``self``."""
        where = f"sequence '{self.name}'"
        if not len(self.gt_ids) == len(self.tracker_ids) == len(self.similarity):
            raise EvaluationInputError(
                f"{where}: gt_ids, tracker_ids and similarity have {len(self.gt_ids)}, "
                f"{len(self.tracker_ids)} and {len(self.similarity)} frames"
            )
        if self._checked:
            return self
        gt = [np.asarray(g, dtype=np.int64).reshape(-1) for g in self.gt_ids]
        trk = [np.asarray(k, dtype=np.int64).reshape(-1) for k in self.tracker_ids]
        sims = []
        for t, (g, k, s) in enumerate(zip(gt, trk, self.similarity, strict=True)):
            s = np.asarray(s, dtype=np.float64)
            if s.shape != (len(g), len(k)):
                raise EvaluationInputError(
                    f"{where}: frame {t} field 'similarity': shape {s.shape}, expected "
                    f"({len(g)}, {len(k)})"
                )
            sims.append(s)
        flat = np.concatenate([s.ravel() for s in sims] or [np.zeros(0)])
        if not np.isfinite(flat).all():
            t = next(t for t, s in enumerate(sims) if not np.isfinite(s).all())
            raise EvaluationInputError(f"{where}: frame {t} field 'similarity' is not finite")
        for name, ids in (("gt_ids", gt), ("tracker_ids", trk)):
            _check_unique_per_frame(ids, where, name)
        self.gt_ids, self.tracker_ids, self.similarity = gt, trk, sims
        self.gt_index, self.n_gt_ids = _relabel(gt)
        self.tracker_index, self.n_tracker_ids = _relabel(trk)
        self._checked = True
        return self


def _check_unique_per_frame(ids: list[IntArray], where: str, name: str) -> None:
    """One sort over the whole sequence instead of one ``np.unique`` per frame."""
    if not ids:
        return
    frame = np.repeat(np.arange(len(ids)), [len(i) for i in ids])
    flat = np.concatenate(ids)
    order = np.lexsort((flat, frame))
    f, v = frame[order], flat[order]
    dup = np.flatnonzero((f[1:] == f[:-1]) & (v[1:] == v[:-1]))
    if len(dup):
        t, value = int(f[dup[0]]), int(v[dup[0]])
        count = int((ids[t] == value).sum())
        raise EvaluationInputError(
            f"{where}: frame {t} field '{name}': id {value} appears {count} times"
        )


def _relabel(ids: list[IntArray]) -> tuple[list[IntArray], int]:
    if not ids:
        return [], 0
    flat = np.concatenate(ids) if ids else np.zeros(0, np.int64)
    uniq, inverse = np.unique(flat, return_inverse=True)
    splits = np.cumsum([len(i) for i in ids])[:-1]
    return [part.astype(np.int64) for part in np.split(inverse, splits)], len(uniq)
