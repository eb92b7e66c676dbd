"""What a person tracker returns for one frame."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class TrackedPerson:
    """One live track after a frame (coordinates in the frame the tracker runs in).

    ``track_id`` is stable while the person is tracked and never reused within the process.
    ``measurement_index`` is the index, in the frame's input list, of the measurement that updated
    the track this frame, or None while it coasts (then ``x``, ``y`` are the prediction).
    ``theta`` is the smoothed facing (None if the track never had a finite one); ``external_id`` is
    the id carried by the last measurement that updated the track (None if it carried none).
    ``in_view``: the track was measured this frame, or its prediction lies inside the camera's
    field of view; ``seeable``: also not hidden behind a nearer person (both always True without a
    view).
    """

    track_id: str
    x: float
    y: float
    vx: float
    vy: float
    theta: float | None
    age_s: float
    hits: int
    confirmed: bool
    time_since_update_s: float
    measurement_index: int | None
    external_id: str | None
    in_view: bool = True
    seeable: bool = True

    @property
    def speed_mps(self) -> float:
        return math.hypot(self.vx, self.vy)

    @property
    def coasting(self) -> bool:
        return self.measurement_index is None


@dataclass(frozen=True)
class TrackingResult:
    """The tracks after one frame, the ids that ended in it, and why anything unusual happened.

    ``skipped`` is True when the whole frame was refused (its stamp); the tracks are then those of
    the last accepted frame, unchanged. ``reasons`` holds one line per cause (a frame refused, a
    reset, a measurement dropped or degraded), ready for a log.
    """

    stamp_ns: object
    tracks: tuple[TrackedPerson, ...]
    ended: tuple[str, ...]
    reasons: tuple[str, ...]
    skipped: bool = False

    def confirmed(self) -> tuple[TrackedPerson, ...]:
        """The tracks a service would publish: confirmed ones, measured or coasting."""
        return tuple(t for t in self.tracks if t.confirmed)
