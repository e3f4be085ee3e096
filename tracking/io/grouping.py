"""Split batched rows by frame index once, instead of masking per frame."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def group_by_frame(frame: NDArray[np.int64]) -> dict[int, NDArray[np.int64]]:
    """{frame: row indices of that frame in their original order}, frames ascending."""
    f = np.asarray(frame)
    if len(f) == 0:
        return {}
    order = np.argsort(f, kind="stable")
    sorted_f = f[order]
    starts = np.flatnonzero(np.r_[True, sorted_f[1:] != sorted_f[:-1]])
    ends = np.r_[starts[1:], len(f)]
    return {int(sorted_f[s]): order[s:e] for s, e in zip(starts, ends, strict=True)}
