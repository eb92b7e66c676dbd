"""An exponential filter over pair scores keyed by person ids: what earlier frames said about a pair.

After each frame the filtered score of a pair (i, j) is ``memory * previous + (1 - memory) * current``
when both i and j were in the previous frame of the stream, and just the current score otherwise:
a person who is new (or back after a miss) starts without history, so a stranger never inherits
someone else's past. ``memory`` = 0 is the single-frame method. Only the past is used: the update
reads the previous filtered matrix and the current frame, nothing later.

Vectorised: the previous ids and matrix are kept, the current ids are mapped onto them, and the
update is one masked numpy expression (a dictionary of pairs would cost ~10 ms at 200 people).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def check_memory(memory: float, where: str = "memory") -> float:
    """``memory`` as a float in [0, 1); ``ValueError`` naming ``where`` otherwise."""
    if isinstance(memory, bool) or not isinstance(memory, (int, float)) or not math.isfinite(memory):
        raise ValueError(f"{where}: must be a number in [0, 1), got {memory!r}")
    if not 0.0 <= memory < 1.0:
        raise ValueError(f"{where}: must be in [0, 1), got {memory!r}")
    return float(memory)


class PairFilter:
    """Filtered (n, n) pair scores over a stream; ``reset`` forgets the past (a stream break)."""

    def __init__(self) -> None:
        self._ids: list[str] = []
        self._matrix = np.zeros((0, 0))

    def reset(self) -> None:
        self._ids, self._matrix = [], np.zeros((0, 0))

    def update(self, ids: Sequence[str], scores: np.ndarray, memory: float) -> np.ndarray:
        """The filtered matrix for this frame (rows and columns in ``ids`` order); becomes the past."""
        ids, current = checked_scores(ids, scores)
        both, past = carried_over(self._ids, self._matrix, ids)
        out = current.copy()
        if memory > 0.0 and both.any():
            out = np.where(both, memory * past + (1.0 - memory) * current, current)
        self._ids, self._matrix = ids, out
        return out


def checked_scores(ids: Sequence[str], scores: np.ndarray) -> tuple[list[str], np.ndarray]:
    """``ids`` as a list and ``scores`` as an (n, n) float array; ``ValueError`` for a shape that
    does not fit or a repeated id."""
    ids = list(ids)
    current = np.asarray(scores, dtype=np.float64)
    if current.shape != (len(ids), len(ids)):
        raise ValueError(f"pair scores of shape {current.shape} for {len(ids)} ids")
    if len(set(ids)) != len(ids):
        raise ValueError("person ids repeat within the frame: pair history would be ambiguous")
    return ids, current


def carried_over(previous_ids: Sequence[str], previous: np.ndarray, ids: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """(both, past), each (n, n) for the current ``ids``: ``both`` is True where both people were
    in the previous frame, ``past`` holds their previous filtered value there (anything elsewhere)."""
    index = {pid: k for k, pid in enumerate(previous_ids)}
    rows = np.array([index.get(pid, -1) for pid in ids], dtype=np.int64)
    known = rows >= 0
    both = known[:, None] & known[None, :]
    if not known.any():
        return both, np.zeros(both.shape)
    safe = np.where(known, rows, 0)
    return both, previous[np.ix_(safe, safe)]
