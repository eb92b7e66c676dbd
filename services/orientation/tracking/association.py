"""Gated assignment of measured people to predicted tracks (one frame).

The cost of pairing track i with measurement j is the negative log-likelihood of the measurement
under the track's predicted Gaussian, up to constants: ``d2 + ln det S`` with ``d2`` the squared
Mahalanobis distance and ``S`` the innovation covariance. The ``ln det S`` term keeps a coasting
track, whose covariance has grown, from winning a measurement that a well-measured track also
explains (with ``d2`` alone, the vaguer track looks closer). A pair is allowed only inside the
chi-square gate and within a Euclidean cap (candidates found with k-d trees); the Hungarian solver
(``linear_sum_assignment``) then maximises the number of allowed pairs and, among those, minimises
their summed cost.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.spatial import KDTree

from common.colour_signature import signature_distance

# Cost given to a forbidden pair: large enough that the solver takes it only when nothing else is
# left, small enough to stay finite (an infinite entry makes the solver reject the whole matrix).
_FORBIDDEN = 1.0e9


@dataclass(frozen=True)
class Assignment:
    """Result of one frame's association: matched (track, measurement) index pairs and the rest."""

    matches: tuple[tuple[int, int], ...]
    unmatched_tracks: tuple[int, ...]
    unmatched_measurements: tuple[int, ...]


class ColourEvidence(NamedTuple):
    """Colour signatures (``common.colour_signature``) for one frame's pairing, NaN where unknown.

    ``track`` (n, 6) and ``measured`` (m, 6) signatures; a pair whose two are both known costs
    ``min((distance / std)^2, max_cost)`` more (the colours' evidence, capped because a single view
    can be off: an arm across the body, a neighbour's colours); for the tracks where ``gated`` (n,)
    is True, a pair farther apart than ``gate`` is not allowed at all.
    """

    track: np.ndarray
    measured: np.ndarray
    gated: np.ndarray
    gate: float
    std: float
    max_cost: float


# Above this many (track, measurement) pairs the candidates come from k-d trees; below it a dense
# distance matrix is cheaper than building the trees (measured: ~0.3 ms for the trees alone).
DENSE_PAIR_LIMIT = 2500


def candidate_pairs(predicted: np.ndarray, z: np.ndarray, max_distance_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(track, measurement) index arrays of every pair within ``max_distance_m`` of each other, sorted.

    In a crowd each track has only a few measurements near it: beyond ``DENSE_PAIR_LIMIT`` pairs
    they are found with two k-d trees, since the dense arithmetic over 200 x 200 pairs cost several
    times the solver itself.
    """
    if len(predicted) * len(z) <= DENSE_PAIR_LIMIT:
        dx = z[None, :, 0] - predicted[:, 0, None]
        dy = z[None, :, 1] - predicted[:, 1, None]
        ti, mj = np.nonzero(dx * dx + dy * dy <= max_distance_m**2)
        return ti.astype(np.int64), mj.astype(np.int64)
    pairs = KDTree(predicted).sparse_distance_matrix(KDTree(z), max_distance_m, output_type="ndarray")
    order = np.lexsort((pairs["j"], pairs["i"]))
    return pairs["i"][order].astype(np.int64), pairs["j"][order].astype(np.int64)


def assign(
    predicted: np.ndarray,
    s: np.ndarray,
    z: np.ndarray,
    gate_chi2: float,
    gate_max_distance_m: float,
    extra_var: np.ndarray | None = None,
    heights: tuple[np.ndarray, np.ndarray, float, float] | None = None,
    colours: ColourEvidence | None = None,
) -> Assignment:
    """Pair predicted track positions (n, 2), innovation covariances s (n, 2, 2) with measurements z (m, 2).

    ``extra_var`` (m,): variance (m^2, per axis) each measurement adds to ``s`` beyond the one ``s``
    was built with (a less precise measurement: a wider gate, and its ``ln det S``).
    ``heights``: ``(track_h (n,), measured_h (m,), std_m, gate_m)``, heights in metres, NaN where
    unknown: a pair whose two heights are both known and differ by more than ``gate_m`` is not
    allowed, and an allowed one costs ``(difference / std_m)^2`` more (the height's negative
    log-likelihood beside the position's).
    ``colours``: the tracks' and the measurements' colour signatures (``ColourEvidence``).
    """
    n, m = len(predicted), len(z)
    if n == 0 or m == 0:
        return Assignment((), tuple(range(n)), tuple(range(m)))
    ti, mj = candidate_pairs(predicted, z, gate_max_distance_m)
    dx = z[mj, 0] - predicted[ti, 0]
    dy = z[mj, 1] - predicted[ti, 1]
    a, b, d = s[ti, 0, 0], s[ti, 0, 1], s[ti, 1, 1]
    if extra_var is not None:
        a, d = a + extra_var[mj], d + extra_var[mj]
    det = a * d - b * b
    d2 = (d * dx * dx - 2.0 * b * dx * dy + a * dy * dy) / det
    inside = d2 <= gate_chi2
    pair_cost = d2 + np.log(det)
    if heights is not None:
        track_h, measured_h, std_m, gate_m = heights
        dh = np.nan_to_num(np.abs(track_h[ti] - measured_h[mj]), nan=0.0)  # unknown: no evidence either way
        inside &= dh <= gate_m
        pair_cost = pair_cost + (dh / std_m) ** 2
    if colours is not None:
        dc = signature_distance(colours.track[ti], colours.measured[mj])  # NaN: either unknown
        inside &= ~(colours.gated[ti] & (dc > colours.gate))
        if colours.max_cost > 0:
            pair_cost = pair_cost + np.minimum(np.nan_to_num(dc / colours.std, nan=0.0) ** 2, colours.max_cost)
    ti, mj = ti[inside], mj[inside]
    if len(ti) == 0:
        return Assignment((), tuple(range(n)), tuple(range(m)))
    cost = np.full((n, m), _FORBIDDEN)
    cost[ti, mj] = pair_cost[inside]
    allowed = np.zeros((n, m), dtype=bool)
    allowed[ti, mj] = True
    r, c = linear_sum_assignment(cost)
    keep = allowed[r, c]
    rows, cols = r[keep].tolist(), c[keep].tolist()
    matched_t, matched_m = set(rows), set(cols)
    return Assignment(
        tuple(zip(rows, cols)),
        tuple(i for i in range(n) if i not in matched_t),
        tuple(j for j in range(m) if j not in matched_m),
    )
