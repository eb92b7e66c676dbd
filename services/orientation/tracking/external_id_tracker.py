"""Third-person mode: people that already carry ids from an external tracker keep them.

An external tracker (a ceiling camera system, the dataset replay tool) has done the association
already; redoing it would only risk swapping its ids. This tracker pairs measurements with tracks
by id alone and adds what the external tracker may not give: the age of each id and a velocity
estimate from the same constant-velocity Kalman filter. Positions and facings pass through as
measured. An id unseen for more than ``max_age_s`` is forgotten (if it comes back it starts again
with age 0). Every track is confirmed: the external tracker decided that.

Per frame only the people of that frame come back, in input order; a measurement without a usable
id (none given, or repeated within the frame) is dropped with a reason.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from common.frame_clock import NS_PER_S, FrameClock
from services.orientation.tracking.measurement import MeasuredPerson, screen
from services.orientation.tracking.params import TrackerParams
from services.orientation.tracking.result import TrackedPerson, TrackingResult
from services.orientation.tracking.track_table import TrackTable


class ExternalIdTracker:
    """Keeps external ids, adds age and velocity; see the module docstring."""

    def __init__(self, params: TrackerParams | None = None) -> None:
        self.params = params or TrackerParams()
        self._table = TrackTable(self.params)
        self._clock = FrameClock(self.params.max_time_jump_s)
        self._last_tracks: tuple[TrackedPerson, ...] = ()

    def reset(self, reason: str) -> TrackingResult:
        """Forget every id's history (ages restart from 0)."""
        ended = tuple(self._table.clear())
        self._last_tracks = ()
        return TrackingResult(self._clock.last_stamp_ns, (), ended, (f"{reason}: tracks reset",))

    def update(self, stamp_ns: int, people: Sequence[MeasuredPerson]) -> TrackingResult:
        """The frame's people with their own ids, their ages (s) and velocities (m/s)."""
        verdict = self._clock.advance(stamp_ns)
        reasons: list[str] = [verdict.reason] if verdict.reason else []
        if verdict.action == "skip":
            return TrackingResult(stamp_ns, self._last_tracks, (), tuple(reasons), skipped=True)
        stamp_ns = verdict.stamp_ns  # a Python int from here on
        table = self._table
        ended: list[str] = table.clear() if verdict.action == "reset" else []
        kept, bad = screen(people, stamp_ns)
        reasons.extend(bad)
        with_id = []
        for m in kept:
            if m.external_id is None:
                reasons.append(
                    f"frame {stamp_ns} measurement {m.input_index}: no usable external id: dropped (third-person mode)"
                )
            else:
                with_id.append(m)

        # Expire first: an id back after more than max_age_s starts afresh, not with a stale velocity.
        unseen_s = (stamp_ns - table.last_hit_ns) / NS_PER_S
        ended.extend(table.keep(unseen_s <= self.params.max_age_s))
        table.predict(verdict.dt_s)
        row_of = {tid: r for r, tid in enumerate(table.ids)}
        known = [(row_of[m.external_id], m) for m in with_id if m.external_id in row_of]
        rows = np.array([r for r, _ in known], dtype=np.int64)
        table.correct(rows, np.array([[m.x, m.y] for _, m in known]).reshape(-1, 2), stamp_ns)

        new = [m for m in with_id if m.external_id not in row_of]
        new_ids: list[str] = [m.external_id for m in new]  # type: ignore[misc]  # filtered above
        new_rows = table.add(new_ids, np.array([[m.x, m.y] for m in new]).reshape(-1, 2), stamp_ns, list(new_ids))
        table.confirmed[new_rows] = True

        records = {t.track_id: t for t in table.snapshot(stamp_ns)}
        out = []
        for m in with_id:
            t = records[m.external_id]  # type: ignore[index]
            out.append(
                TrackedPerson(t.track_id, m.x, m.y, t.vx, t.vy, m.theta, t.age_s, t.hits, True, 0.0, m.input_index, m.external_id)
            )
        self._last_tracks = tuple(out)
        return TrackingResult(stamp_ns, self._last_tracks, tuple(ended), tuple(reasons))
