"""Two confirmed tracks on one person (``lifecycle.merge_within_m``; not in the paper).

JPDA lets two tracks share one person's detections: each takes part of the same probability,
both follow the person, and both are reported, one matching the person and the other a false
box beside it (on the benchmark's val split about 40% of the full pipeline's false boxes lay
within 0.3 m of a person another reported box already matched). People do not stand closer than
about a body's width (the labels' boxes are 0.62 m wide), so of confirmed tracks whose ground
centres are closer than ``merge_within_m``, only the one with the lowest id (the oldest, or the
one that took an ended track's id) survives; the others are deleted as duplicates, and are not
kept for re-identification.

Frames: x, y are the tracker's ground frame (metres).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def coincident(xy: NDArray[np.float64], ids: NDArray[np.int64], min_m: float) -> NDArray[np.bool_]:
    """(K,) mask of the duplicates among K tracks (ground centres xy (K, 2), unique ids (K,)):
    in order of id, a track is a duplicate when a track kept before it lies closer than
    ``min_m`` metres."""
    dup = np.zeros(len(xy), dtype=bool)
    if len(xy) < 2:
        return dup
    near = ((xy[:, None, :] - xy[None, :, :]) ** 2).sum(axis=2) < min_m * min_m
    kept = np.zeros(len(xy), dtype=bool)
    for i in np.argsort(ids, kind="stable"):
        if (near[i] & kept).any():
            dup[i] = True
        else:
            kept[i] = True
    return dup
