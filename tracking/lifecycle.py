"""The track state machine, in one place.

    TENTATIVE --(hits >= n_init)--> CONFIRMED
    TENTATIVE --(misses >= tentative_n_term)--> DELETED
    CONFIRMED --(misses >= n_term)--> DELETED

``hits`` counts matched frames; ``misses`` counts consecutive unmatched frames (reset by a match).
Births (new TENTATIVE tracks) come only from detections outside every track's gate.
``TrackTable`` holds the tracks themselves: births append rows, deletions select them.
``FrameClock`` measures the time between frames; a gap longer than ``max_gap_s`` ends every track.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any, TypeVar

import numpy as np

from tracking.geometry.transforms import FloatArray

TENTATIVE, CONFIRMED, DELETED = 0, 1, 2
STATE_NAMES = ("tentative", "confirmed", "deleted")


@dataclass(frozen=True)
class Lifecycle:
    n_init: int
    n_term: int
    tentative_n_term: int = 1

    def advance(
        self, state: np.ndarray, hits: np.ndarray, misses: np.ndarray, matched: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """New (state, hits, misses) for (T,) int arrays after one frame's (T,) bool ``matched``."""
        hits = hits + matched
        misses = np.where(matched, 0, misses + 1)
        state = state.copy()
        promote = (state == TENTATIVE) & (hits >= self.n_init)
        state[promote] = CONFIRMED
        kill_tentative = (state == TENTATIVE) & (misses >= self.tentative_n_term)
        kill_confirmed = (state == CONFIRMED) & (misses >= self.n_term)
        state[kill_tentative | kill_confirmed] = DELETED
        return state, hits, misses

    def born(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(state, hits, misses) of n new tracks: their first detection counts as a hit."""
        state = np.full(n, CONFIRMED if self.n_init <= 1 else TENTATIVE, dtype=np.int64)
        return state, np.ones(n, dtype=np.int64), np.zeros(n, dtype=np.int64)


@dataclass(frozen=True)
class FrameTime:
    """The time a tracker predicts over between its previous frame and this one.

    dt_s: seconds; periods: dt_s in frame periods (the process noise is per period; exactly the
    frame index difference when timed by the fixed rate); gap: dt_s exceeds the horizon, every
    live track ends; timed_by: 'timestamp' or 'frame_rate'.
    """

    dt_s: float
    periods: float
    gap: bool
    timed_by: str


class FrameClock:
    """Time between consecutive frames: the timestamps' difference where this frame and the
    previous one both have a usable timestamp, else ``frame_period_s`` x the frame index
    difference (KITTI, the golden scenes, npz files without timestamps).

    A timestamp that is not finite or not after the previous frame's is reported through
    ``bad(message)`` (which raises or counts, per ``on_bad_detection``); if ``bad`` returns, the
    frame is timed by the fixed rate and the clock restarts from the next frame's timestamp (so a
    clock reset or one glitched stamp costs two fixed-rate steps, never a huge dt).

    ``now_s``: seconds since the first frame's start, the sum of every step's ``dt_s`` (the
    first frame counts one period): the time in which ``tracking.lost_tracks`` waits.
    """

    def __init__(self, frame_period_s: float, max_gap_s: float | None) -> None:
        self.frame_period_s = float(frame_period_s)
        self.max_gap_s = max_gap_s
        self.reset()

    def reset(self) -> None:
        self._frame: int | None = None
        self._stamp: float | None = None  # the previous frame's usable timestamp
        self.now_s = 0.0

    def advance(self, frame: int, timestamp: float | None, bad: Callable[[str], None]) -> FrameTime:
        """FrameTime from the previous frame to ``frame`` (index strictly increasing, checked by
        the caller); the first frame has dt_s = one period and no gap."""
        steps = 1 if self._frame is None else frame - self._frame
        prev, stamp = self._stamp, None
        if timestamp is not None:
            t = float(timestamp)
            if not math.isfinite(t):
                bad(f"frame {frame}: timestamp {t} is not finite")
            elif prev is not None and t <= prev:
                bad(
                    f"frame {frame}: timestamp {t!r} s is not after the previous frame "
                    f"{self._frame}'s {prev!r} s (timestamps must increase)"
                )
            else:
                stamp = t
        first = self._frame is None
        self._frame, self._stamp = frame, stamp
        if stamp is not None and prev is not None:
            dt = stamp - prev
            out = FrameTime(dt, dt / self.frame_period_s, False, "timestamp")
        else:
            out = FrameTime(self.frame_period_s * steps, steps, False, "frame_rate")
        self.now_s += out.dt_s
        if not first and self.max_gap_s is not None and out.dt_s > self.max_gap_s:
            return FrameTime(out.dt_s, out.periods, True, out.timed_by)
        return out


def birth_mask(gate: np.ndarray, scores: np.ndarray, min_score: float) -> np.ndarray:
    """(M,) detections that start tracks: in no track's gate and scoring at least ``min_score``."""
    return ~gate.any(axis=0) & (scores >= min_score)


def column(*trailing: int, dtype: type = np.float64) -> Any:
    """A ``TrackTable`` field: a (T, *trailing) array of ``dtype``."""
    return field(metadata={"trailing": trailing, "dtype": dtype})


def optional_column() -> Any:
    """A ``TrackTable`` field: a (T, F) float array whose F is known from the first data, or None
    until then (appearance features); rows of tracks that never had one are NaN."""
    return field(metadata={"optional": True})


Table = TypeVar("Table", bound="TrackTable")


@dataclass
class TrackTable:
    """A tracker's live tracks as aligned arrays, one row per track.

    Subclasses declare their fields with ``column`` / ``optional_column``; ``empty``, ``select``
    and ``append`` act on every declared field, so a new per-track array is one line.
    """

    @classmethod
    def empty(cls: type[Table]) -> Table:
        kw: dict[str, Any] = {}
        for f in fields(cls):
            if f.metadata.get("optional"):
                kw[f.name] = None
            else:
                kw[f.name] = np.zeros((0, *f.metadata["trailing"]), dtype=f.metadata["dtype"])
        return cls(**kw)

    def __len__(self) -> int:
        return len(getattr(self, next(iter(self.__dataclass_fields__))))

    def select(self: Table, keep: np.ndarray) -> Table:
        """The tracks where ``keep`` (a (T,) bool mask or index array)."""
        kw: dict[str, Any] = {}
        for name in self.__dataclass_fields__:  # the declared fields, in order
            v = getattr(self, name)
            kw[name] = None if v is None else v[keep]
        return type(self)(**kw)

    def append(self: Table, other: Table) -> Table:
        """These tracks followed by ``other``'s; an optional field only one side has is NaN on
        the other side's rows."""
        n_self, n_other = len(self), len(other)
        kw: dict[str, Any] = {}
        for name in self.__dataclass_fields__:  # the declared fields, in order
            a, b = getattr(self, name), getattr(other, name)
            if a is None and b is None:
                kw[name] = None
                continue
            if a is None:
                a = np.full((n_self, b.shape[1]), np.nan)
            if b is None:
                b = np.full((n_other, a.shape[1]), np.nan)
            kw[name] = np.concatenate([a, b])
        return type(self)(**kw)

    def ensure(self, name: str, dim: int) -> FloatArray:
        """The optional field ``name``, created as (T, dim) NaN if it is still None."""
        v = getattr(self, name)
        if v is None:
            v = np.full((len(self), dim), np.nan)
            setattr(self, name, v)
        return v
