"""The track state machine, in one place.

    TENTATIVE --(hits >= n_init)--> CONFIRMED
    TENTATIVE --(misses >= tentative_n_term)--> DELETED
    CONFIRMED --(misses >= n_term)--> DELETED

``hits`` counts matched frames; ``misses`` counts consecutive unmatched frames (reset by a match).
Births (new TENTATIVE tracks) come only from detections outside every track's gate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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


def birth_mask(gate: np.ndarray, scores: np.ndarray, min_score: float) -> np.ndarray:
    """(M,) detections that start tracks: in no track's gate and scoring at least ``min_score``."""
    return ~gate.any(axis=0) & (scores >= min_score)
