"""Give a person who comes back into view the id of the track they had before (re-identification).

A turning robot looks away from everyone for most of each turn; a person who shifted or walked a
little while unseen comes back outside their old track's gate, or first shows at the image's edge
cut off and misplaced, and starts a new track. ``reidentify`` looks, after each frame's
association and births, for pairs of

- a lost track: confirmed, not measured this frame, unmeasured for at least ``lost_after_s``, with
  a known height (``TrackTable.height_estimate``); and
- a young track: measured this frame, born at most ``reid_young_s`` ago and after the lost track's
  last measurement (so the two were never seen at once: they can be one person), with a known
  height;

whose heights differ by at most ``reid_height_gate_m`` and whose positions (the lost track's
prediction, the young track's estimate) by at most ``reid_max_distance_m``. The pairs are chosen
by one assignment (``linear_sum_assignment``) on ``(distance / reid_max_distance_m)^2 +
(height difference / height_std_m)^2``. The young track then takes the lost track's id, age and
confirmation (``TrackTable.take_over``) and the lost track is removed: the person is published
under their old id again.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from common.frame_clock import NS_PER_S
from services.orientation.tracking.params import TrackerParams
from services.orientation.tracking.track_table import TrackTable

_FORBIDDEN = 1.0e9


def reid_pairs(table: TrackTable, stamp_ns: int, params: TrackerParams) -> list[tuple[int, int]]:
    """(lost row, young row) pairs to merge this frame (none when ``reid_max_distance_m`` is 0)."""
    if params.reid_max_distance_m <= 0 or len(table) < 2:
        return []
    measured = np.array([i is not None for i in table.measured_index], dtype=bool)
    unseen_s = (stamp_ns - table.last_hit_ns) / NS_PER_S
    age_s = (stamp_ns - table.born_ns) / NS_PER_S
    lost = np.nonzero(table.confirmed & ~measured & (unseen_s >= params.lost_after_s))[0]
    young = np.nonzero(measured & (age_s <= params.reid_young_s + 1e-9))[0]
    if len(lost) == 0 or len(young) == 0:  # most frames: no median taken
        return []
    height = table.height_estimate()
    lost, young = lost[np.isfinite(height[lost])], young[np.isfinite(height[young])]
    if len(lost) == 0 or len(young) == 0:
        return []
    d = np.hypot(
        table.state[young, 0][None, :] - table.state[lost, 0][:, None],
        table.state[young, 1][None, :] - table.state[lost, 1][:, None],
    )
    dh = np.abs(height[young][None, :] - height[lost][:, None])
    later = table.born_ns[young][None, :] > table.last_hit_ns[lost][:, None]
    allowed = later & (d <= params.reid_max_distance_m) & (dh <= params.reid_height_gate_m)
    if not allowed.any():
        return []
    cost = np.where(allowed, (d / params.reid_max_distance_m) ** 2 + (dh / params.height_std_m) ** 2, _FORBIDDEN)
    r, c = linear_sum_assignment(cost)
    return [(int(lost[i]), int(young[j])) for i, j in zip(r, c) if allowed[i, j]]
