"""Gated assignment of measured people to predicted tracks (one frame).

The cost of pairing track i with measurement j is the negative log-likelihood of the measurement
under the track's predicted Gaussian, up to constants: ``d2 + ln det S`` with ``d2`` the squared
Mahalanobis distance and ``S`` the innovation covariance. The ``ln det S`` term keeps a coasting
track, whose covariance has grown, from winning a measurement that a well-measured track also
explains (with ``d2`` alone, the vaguer track looks closer). A pair is allowed only inside the
chi-square gate and within a Euclidean cap; the Hungarian solver (``linear_sum_assignment``) then
minimises the summed cost over the allowed pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

# Cost given to a forbidden pair: large enough that the solver takes it only when nothing else is
# left, small enough to stay finite (an infinite entry makes the solver reject the whole matrix).
_FORBIDDEN = 1.0e9


@dataclass(frozen=True)
class Assignment:
    """Result of one frame's association: matched (track, measurement) index pairs and the rest."""

    matches: tuple[tuple[int, int], ...]
    unmatched_tracks: tuple[int, ...]
    unmatched_measurements: tuple[int, ...]


def mahalanobis_squared(dx: np.ndarray, dy: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(n, m) squared Mahalanobis distances of offsets (dx, dy), each (n, m), under track covariances s (n, 2, 2)."""
    a, b, d = s[:, 0, 0, None], s[:, 0, 1, None], s[:, 1, 1, None]
    return (d * dx * dx - 2.0 * b * dx * dy + a * dy * dy) / (a * d - b * b)


def assign(predicted: np.ndarray, s: np.ndarray, z: np.ndarray, gate_chi2: float, gate_max_distance_m: float) -> Assignment:
    """Pair predicted track positions (n, 2), innovation covariances s (n, 2, 2) with measurements z (m, 2)."""
    n, m = len(predicted), len(z)
    if n == 0 or m == 0:
        return Assignment((), tuple(range(n)), tuple(range(m)))
    # offsets computed once and shared by both gates (a (n, m, 2) array and np.linalg.norm cost more
    # than the solver at 200 people)
    dx = z[None, :, 0] - predicted[:, 0, None]
    dy = z[None, :, 1] - predicted[:, 1, None]
    d2 = mahalanobis_squared(dx, dy, s)
    allowed = (d2 <= gate_chi2) & (dx * dx + dy * dy <= gate_max_distance_m**2)
    log_det = np.log(s[:, 0, 0] * s[:, 1, 1] - s[:, 0, 1] ** 2)
    cost = np.where(allowed, d2 + log_det[:, None], _FORBIDDEN)
    rows, cols = linear_sum_assignment(cost)
    keep = allowed[rows, cols]
    matches = tuple(zip(rows[keep].tolist(), cols[keep].tolist()))
    matched_t = set(rows[keep].tolist())
    matched_m = set(cols[keep].tolist())
    return Assignment(matches, tuple(i for i in range(n) if i not in matched_t), tuple(j for j in range(m) if j not in matched_m))
