"""Give a person who comes back into view the id of the track they had before (re-identification).

A turning robot looks away from everyone for most of each turn; a person who shifted or walked
while unseen comes back outside their old track's gate, or first shows at the image's edge cut off
and misplaced, and starts a new track. ``reid_pairs`` looks, after each frame's association and
births, for pairs of

- a lost track: confirmed, not measured this frame, unmeasured for at least ``lost_after_s``; and
- a young track: measured this frame, born at most ``reid_young_s`` ago and after the lost track's
  last measurement (so the two were never seen at once: they can be one person),

that look alike:

- both with clothing colours (``common.colour_signature``; the lost track from at least
  ``MIN_LOST_COLOUR_SAMPLES`` views, the young one from one): signatures within ``colour_gate``,
  positions (the lost track's prediction, the young track's estimate) within
  ``reid_colour_max_distance_m``, heights (where both are known) within ``reid_colour_height_gate_m``;
- otherwise, both with a known height (``TrackTable.height_estimate``): heights within
  ``reid_height_gate_m`` and positions within ``reid_max_distance_m``.

Colours that are known on both and disagree forbid the pair. The pairs are chosen by one assignment
(``linear_sum_assignment``) on ``(distance / its limit)^2 + (height difference / height_std_m)^2
+ (colour distance / colour_std)^2`` (the terms that are known). The young track then takes the
lost track's id, age and confirmation (``TrackTable.take_over``) and the lost track is removed:
the person is published under their old id again, from the frame their colours are first seen.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from common.colour_signature import signature_distance
from common.frame_clock import NS_PER_S
from services.orientation.tracking.params import TrackerParams
from services.orientation.tracking.track_table import TrackTable

_FORBIDDEN = 1.0e9
# Views a lost track's colours need before they decide a re-identification: a median of a few
# unoccluded views, not one odd box.
MIN_LOST_COLOUR_SAMPLES = 3


def measured_rows(table: TrackTable) -> np.ndarray:
    """(n,) True for the tracks measured this frame."""
    return np.array([i is not None for i in table.measured_index], dtype=bool)


def young_rows(table: TrackTable, stamp_ns: int, params: TrackerParams, with_colours: bool = False) -> np.ndarray:
    """Rows of the tracks measured this frame and born at most ``reid_young_s`` ago (``with_colours``:
    and with at least one colour signature): the candidates for taking an older track's id."""
    age_s = (stamp_ns - table.born_ns) / NS_PER_S
    young = measured_rows(table) & (age_s <= params.reid_young_s + 1e-9)
    if with_colours:
        young &= table.colour_count >= 1
    out: np.ndarray = np.nonzero(young)[0]
    return out


def floor_distances(old_xy: np.ndarray, young_xy: np.ndarray) -> np.ndarray:
    """(len(old_xy), len(young_xy)) distances on the floor between two sets of positions (k, 2), m."""
    out: np.ndarray = np.hypot(
        young_xy[None, :, 0] - old_xy[:, None, 0],
        young_xy[None, :, 1] - old_xy[:, None, 1],
    )
    return out


def assigned_pairs(old: np.ndarray, young: np.ndarray, allowed: np.ndarray, cost: np.ndarray) -> list[tuple[int, int]]:
    """(old row, young row) pairs of one assignment on ``cost`` over the ``allowed`` pairs (both (O, Y))."""
    if not allowed.any():
        return []
    r, c = linear_sum_assignment(np.where(allowed, cost, _FORBIDDEN))
    return [(int(old[i]), int(young[j])) for i, j in zip(r, c) if allowed[i, j]]


def reid_pairs(table: TrackTable, stamp_ns: int, params: TrackerParams) -> list[tuple[int, int]]:
    """(lost row, young row) pairs to merge this frame (none when ``reid_max_distance_m`` is 0)."""
    if params.reid_max_distance_m <= 0 or len(table) < 2:
        return []
    unseen_s = (stamp_ns - table.last_hit_ns) / NS_PER_S
    lost = np.nonzero(table.confirmed & ~measured_rows(table) & (unseen_s >= params.lost_after_s))[0]
    young = young_rows(table, stamp_ns, params)
    if len(lost) == 0 or len(young) == 0:  # most frames: no median taken
        return []
    height = table.height_estimate()
    dh = np.abs(height[young][None, :] - height[lost][:, None])  # NaN where either is unknown
    d = floor_distances(table.state[lost, :2], table.state[young, :2])
    later = table.born_ns[young][None, :] > table.last_hit_ns[lost][:, None]
    by_height = later & (d <= params.reid_max_distance_m) & (dh <= params.reid_height_gate_m)
    cost = (d / params.reid_max_distance_m) ** 2 + np.nan_to_num(dh / params.height_std_m, nan=0.0) ** 2
    allowed = by_height
    if params.colour_gate > 0:
        lost_sig = table.colour_estimate(lost, MIN_LOST_COLOUR_SAMPLES)
        young_sig = table.colour_estimate(young, 1)
        known, by_colour, colour_cost = colour_rule(lost_sig, young_sig, d, dh, params, params.reid_colour_max_distance_m)
        allowed = np.where(known, later & by_colour, by_height)
        cost = np.where(known, colour_cost, cost)
    return assigned_pairs(lost, young, allowed, cost)


def colour_rule(
    lost_sig: np.ndarray, young_sig: np.ndarray, d: np.ndarray, dh: np.ndarray, params: TrackerParams, max_distance_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The colour path of a re-identification between lost tracks (signatures ``lost_sig``
    (L, SIGNATURE_SIZE)) and young ones (``young_sig`` (Y, SIGNATURE_SIZE)), ``d`` (L, Y) metres
    apart with heights ``dh`` (L, Y) apart (NaN: unknown): (known, allowed, cost), each (L, Y).
    ``known``: both signatures share an entry; ``allowed``: the colours agree (``colour_gate``),
    the pair is within ``max_distance_m`` and no known height differs by more than
    ``reid_colour_height_gate_m``; ``cost``: the assignment cost of the pair."""
    dc = signature_distance(lost_sig[:, None, :], young_sig[None, :, :])
    known = np.isfinite(dc)
    allowed = (
        known
        & (dc <= params.colour_gate)
        & (d <= max_distance_m)
        & ~(dh > params.reid_colour_height_gate_m)  # an unknown height does not forbid
    )
    cost = (
        (d / max_distance_m) ** 2
        + np.nan_to_num(dh / params.height_std_m, nan=0.0) ** 2
        + np.nan_to_num(dc / params.colour_std, nan=0.0) ** 2
    )
    return known, allowed, cost


def duplicate_pairs(table: TrackTable, stamp_ns: int, params: TrackerParams) -> list[tuple[int, int]]:
    """(older row, young row) pairs of tracks that are one person: the young track (born at most
    ``reid_young_s`` ago) within ``duplicate_distance_m`` of a confirmed older one, colours within
    ``colour_gate`` of each other, and not both measured this frame (one person gives one measurement).
    A view of the person whose colours were off kept it from its track and started the young one;
    left alone, the two would take the person's measurements in turn. None when
    ``duplicate_distance_m`` or ``colour_gate`` is 0."""
    if params.duplicate_distance_m <= 0 or params.colour_gate <= 0 or len(table) < 2:
        return []
    measured = measured_rows(table)
    young = young_rows(table, stamp_ns, params, with_colours=True)
    older = np.nonzero(table.confirmed & (table.colour_count >= MIN_LOST_COLOUR_SAMPLES))[0]
    if len(young) == 0 or len(older) == 0:
        return []
    d = floor_distances(table.state[older, :2], table.state[young, :2])
    dc = signature_distance(
        table.colour_estimate(older, MIN_LOST_COLOUR_SAMPLES)[:, None, :], table.colour_estimate(young, 1)[None, :, :]
    )
    allowed = (
        (d <= params.duplicate_distance_m)
        & (dc <= params.colour_gate)
        & ~measured[older][:, None]
        & (table.born_ns[older][:, None] < table.born_ns[young][None, :])
    )
    cost = (d / params.duplicate_distance_m) ** 2 + np.nan_to_num(dc / params.colour_std, nan=0.0) ** 2
    return assigned_pairs(older, young, allowed, cost)
