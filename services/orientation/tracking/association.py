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


def mahalanobis_squared(predicted: np.ndarray, s: np.ndarray, z: np.ndarray) -> np.ndarray:
    """(n, m) squared Mahalanobis distances of measurements z (m, 2) from predictions (n, 2), covariances s (n, 2, 2)."""
    a, b, d = s[:, 0, 0], s[:, 0, 1], s[:, 1, 1]
    det = a * d - b * b
    diff = z[None, :, :] - predicted[:, None, :]  # (n, m, 2)
    dx, dy = diff[..., 0], diff[..., 1]
    return (d[:, None] * dx * dx - 2.0 * b[:, None] * dx * dy + a[:, None] * dy * dy) / det[:, None]


def assign(predicted: np.ndarray, s: np.ndarray, z: np.ndarray, gate_chi2: float, gate_max_distance_m: float) -> Assignment:
    """Pair predicted track positions (n, 2), innovation covariances s (n, 2, 2) with measurements z (m, 2)."""
    n, m = len(predicted), len(z)
    if n == 0 or m == 0:
        return Assignment((), tuple(range(n)), tuple(range(m)))
    d2 = mahalanobis_squared(predicted, s, z)
    distance = np.linalg.norm(z[None, :, :] - predicted[:, None, :], axis=2)
    allowed = (d2 <= gate_chi2) & (distance <= gate_max_distance_m)
    log_det = np.log(s[:, 0, 0] * s[:, 1, 1] - s[:, 0, 1] ** 2)
    cost = np.where(allowed, d2 + log_det[:, None], _FORBIDDEN)
    rows, cols = linear_sum_assignment(cost)
    matches = tuple((int(r), int(c)) for r, c in zip(rows, cols) if allowed[r, c])
    matched_t = {r for r, _ in matches}
    matched_m = {c for _, c in matches}
    return Assignment(matches, tuple(i for i in range(n) if i not in matched_t),
                      tuple(j for j in range(m) if j not in matched_m))
