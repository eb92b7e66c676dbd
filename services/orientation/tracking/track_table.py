"""The live tracks of one tracker as parallel arrays (one row per track).

Both trackers keep their tracks here: the Kalman state and covariance as stacked arrays (so that a
frame is a few batched numpy calls), the life-cycle counters, the smoothed facing and the ids. Rows
are kept in order of birth; removing tracks keeps the order of the rest.
"""

from __future__ import annotations

import numpy as np

from common.colour_signature import SIGNATURE_SIZE
from common.frame_clock import NS_PER_S
from services.orientation.tracking import kalman
from services.orientation.tracking.orientation_smoothing import angles, fuse_heading, measurement_weight, smooth, unit_vectors
from services.orientation.tracking.params import TrackerParams
from services.orientation.tracking.result import TrackedPerson

# Heights kept per track (the last this many measured): their median is the track's height, robust
# to the odd box that an occluder or a raised arm makes too short or too tall.
HEIGHT_SAMPLES = 15
# Measured heights a track needs before its height is used to judge a pairing.
MIN_HEIGHT_SAMPLES = 3
# Colour signatures kept per track (the last this many unoccluded views; their median is the track's).
COLOUR_SAMPLES = 15


class TrackTable:
    """Arrays of every live track; the trackers decide who is matched, born and removed."""

    def __init__(self, params: TrackerParams) -> None:
        self.params = params
        self.ids: list[str] = []
        self.external_ids: list[str | None] = []
        self.state = np.zeros((0, kalman.STATE_DIM))
        self.cov = np.zeros((0, kalman.STATE_DIM, kalman.STATE_DIM))
        self.born_ns = np.zeros(0, dtype=np.int64)
        self.last_hit_ns = np.zeros(0, dtype=np.int64)
        self.facing_ns = np.zeros(0, dtype=np.int64)
        self.hits = np.zeros(0, dtype=np.int64)
        self.whole_hits = np.zeros(0, dtype=np.int64)  # hits from boxes clear of the image's sides
        self.misses = np.zeros(0, dtype=np.int64)
        self.in_view = np.zeros(0, dtype=bool)  # measured, or predicted inside the field of view, in the last frame
        self.seeable = np.zeros(0, dtype=bool)  # ... and not hidden behind a nearer person
        self.missed_in_view_s = np.zeros(0)  # time unmeasured since the last hit while the camera could see the track
        self.confirmed = np.zeros(0, dtype=bool)
        self.facing = np.zeros((0, 2))
        self.has_facing = np.zeros(0, dtype=bool)
        self.heights = np.full((0, HEIGHT_SAMPLES), np.nan)  # ring buffer of measured heights (m), NaN: none
        self.height_count = np.zeros(0, dtype=np.int64)  # heights measured so far (next slot: count % samples)
        self.colours = np.full((0, COLOUR_SAMPLES, SIGNATURE_SIZE), np.nan)  # ring buffer of colour signatures
        self.colour_count = np.zeros(0, dtype=np.int64)
        self.colour_pending = np.zeros(0, dtype=bool)  # unseen a while, no view with colours since (association)
        self.colour_median = np.full((0, SIGNATURE_SIZE), np.nan)  # median of the ring, kept up to date
        self.measured_index: list[int | None] = []

    def __len__(self) -> int:
        return len(self.ids)

    def predict(self, dt_s: float) -> None:
        if len(self) and dt_s > 0:
            prm = self.params
            self.state, self.cov = kalman.predict(self.state, self.cov, dt_s, prm.acceleration_psd)
            if prm.max_position_std_m > 0:
                self.cov = kalman.cap_uncertainty(self.cov, prm.max_position_std_m**2, prm.initial_velocity_std_mps**2)

    def damp_velocity(self, rows: np.ndarray, dt_s: float) -> None:
        """Decay the velocity of the coasting tracks at ``rows`` over ``dt_s`` (``coast_velocity_time_constant_s``)."""
        tau = self.params.coast_velocity_time_constant_s
        if len(rows) and tau > 0 and dt_s > 0:
            self.state[rows, 2:] *= np.exp(-dt_s / tau)

    def innovation_covariance(self) -> np.ndarray:
        return kalman.innovation_covariance(self.cov, self.params.measurement_std_m**2)

    def _enough_hits(self, rows: np.ndarray) -> np.ndarray:
        """Whether the tracks at ``rows`` have the hits to be confirmed (``min_hits``; with
        ``edge_confirms`` off, only hits from boxes clear of the image's sides count)."""
        hits = self.hits[rows] if self.params.edge_confirms else self.whole_hits[rows]
        out: np.ndarray = hits >= self.params.min_hits
        return out

    def correct(
        self, rows: np.ndarray, z: np.ndarray, stamp_ns: int, var: np.ndarray | None = None, whole: np.ndarray | None = None
    ) -> None:
        """Kalman-update the tracks at ``rows`` with positions ``z`` (variances ``var`` per
        measurement, default ``measurement_std_m**2``) and count a hit for each (``whole``: 1 where
        the box was clear of the image's sides, 0 where not; default all 1)."""
        if len(rows) == 0:
            return
        r = self.params.measurement_std_m**2 if var is None else var
        x, p = kalman.update(self.state[rows], self.cov[rows], z, r)
        self.state[rows] = x
        self.cov[rows] = p
        self.hits[rows] += 1
        self.whole_hits[rows] += 1 if whole is None else whole
        self.misses[rows] = 0
        self.missed_in_view_s[rows] = 0.0
        self.in_view[rows] = True
        self.seeable[rows] = True
        self.last_hit_ns[rows] = stamp_ns
        self.confirmed[rows] |= self._enough_hits(rows)

    def add_heights(self, rows: np.ndarray, heights_m: np.ndarray) -> None:
        """Record measured heights (m) for the tracks at ``rows`` (NaN entries are skipped)."""
        ok = np.isfinite(heights_m)
        rows, heights_m = rows[ok], heights_m[ok]
        if len(rows) == 0:
            return
        self.heights[rows, self.height_count[rows] % HEIGHT_SAMPLES] = heights_m
        self.height_count[rows] += 1

    def height_estimate(self) -> np.ndarray:
        """(n,) each track's height (median of its recent measured heights, m), NaN with fewer
        than ``MIN_HEIGHT_SAMPLES``."""
        out = np.full(len(self), np.nan)
        known = self.height_count >= MIN_HEIGHT_SAMPLES
        if known.any():
            out[known] = nan_median_over_samples(self.heights[known][:, :, None])[:, 0]
        return out

    def add_colours(self, rows: np.ndarray, signatures: np.ndarray) -> None:
        """Record colour signatures ``signatures`` (k, ``SIGNATURE_SIZE``) for the tracks at ``rows``
        (rows of all-NaN signatures, i.e. none measured, are skipped)."""
        ok = np.isfinite(signatures).any(axis=1) if len(signatures) else np.zeros(0, dtype=bool)
        rows, signatures = rows[ok], signatures[ok]
        if len(rows) == 0:
            return
        self.colours[rows, self.colour_count[rows] % COLOUR_SAMPLES] = signatures
        self.colour_count[rows] += 1
        self._refresh_colour_median(rows)

    def _refresh_colour_median(self, rows: np.ndarray) -> None:
        self.colour_median[rows] = nan_median_over_samples(self.colours[rows])

    def colour_estimate(self, rows: np.ndarray, min_samples: int = 1) -> np.ndarray:
        """(len(rows), ``SIGNATURE_SIZE``) the colour signature of the tracks at ``rows`` (per entry,
        the median of the recent views that saw it), NaN for tracks with fewer than ``min_samples`` views."""
        out: np.ndarray = np.where((self.colour_count[rows] >= max(1, min_samples))[:, None], self.colour_median[rows], np.nan)
        return out

    def update_facing(self, rows: np.ndarray, theta: np.ndarray, confidence: np.ndarray, stamp_ns: int) -> None:
        """Pull the facing of the tracks at ``rows`` toward measured angles ``theta`` (weights scaled by ``confidence``).

        Call after ``correct``, so that heading fusion sees the updated velocity. The weight of each
        measurement follows the time since that track's facing was last updated, not the frame
        interval: after an occlusion the old facing is stale and the new one counts more.
        """
        if len(rows) == 0:
            return
        prm = self.params
        measured = unit_vectors(theta)
        if prm.fuse_heading:
            measured = fuse_heading(
                measured,
                self.state[rows, 2:],
                prm.heading_fusion_min_speed_mps,
                prm.heading_fusion_weight,
                prm.heading_fusion_max_speed_mps,
            )
        dt = (stamp_ns - self.facing_ns[rows]) / NS_PER_S
        weight = measurement_weight(dt, prm.orientation_time_constant_s) * confidence
        self.facing[rows] = smooth(self.facing[rows], self.has_facing[rows], measured, weight)
        self.has_facing[rows] = True
        self.facing_ns[rows] = stamp_ns

    def add(
        self,
        ids: list[str],
        z: np.ndarray,
        stamp_ns: int,
        external_ids: list[str | None],
        std_m: np.ndarray | None = None,
        whole: np.ndarray | None = None,
    ) -> np.ndarray:
        """Append newborn tracks at positions ``z`` (one hit each; position standard deviations
        ``std_m``, default ``measurement_std_m``); returns their rows."""
        n = len(ids)
        if n == 0:
            return np.zeros(0, dtype=np.int64)
        start = len(self)
        std = self.params.measurement_std_m if std_m is None else std_m
        x, p = kalman.initial_state(z, std, self.params.initial_velocity_std_mps)
        self.ids.extend(ids)
        self.external_ids.extend(external_ids)
        self.measured_index.extend([None] * n)
        self.state = np.concatenate([self.state, x])
        self.cov = np.concatenate([self.cov, p])
        stamps = np.full(n, stamp_ns, dtype=np.int64)
        self.born_ns = np.concatenate([self.born_ns, stamps])
        self.last_hit_ns = np.concatenate([self.last_hit_ns, stamps])
        self.facing_ns = np.concatenate([self.facing_ns, stamps])
        self.hits = np.concatenate([self.hits, np.ones(n, dtype=np.int64)])
        self.whole_hits = np.concatenate([self.whole_hits, np.ones(n, dtype=np.int64) if whole is None else whole])
        self.misses = np.concatenate([self.misses, np.zeros(n, dtype=np.int64)])
        self.missed_in_view_s = np.concatenate([self.missed_in_view_s, np.zeros(n)])
        self.in_view = np.concatenate([self.in_view, np.ones(n, dtype=bool)])
        self.seeable = np.concatenate([self.seeable, np.ones(n, dtype=bool)])
        self.confirmed = np.concatenate([self.confirmed, np.zeros(n, dtype=bool)])
        self.confirmed[start:] = self._enough_hits(np.arange(start, start + n))
        self.facing = np.concatenate([self.facing, np.zeros((n, 2))])
        self.has_facing = np.concatenate([self.has_facing, np.zeros(n, dtype=bool)])
        self.heights = np.concatenate([self.heights, np.full((n, HEIGHT_SAMPLES), np.nan)])
        self.height_count = np.concatenate([self.height_count, np.zeros(n, dtype=np.int64)])
        self.colours = np.concatenate([self.colours, np.full((n, COLOUR_SAMPLES, SIGNATURE_SIZE), np.nan)])
        self.colour_count = np.concatenate([self.colour_count, np.zeros(n, dtype=np.int64)])
        self.colour_pending = np.concatenate([self.colour_pending, np.zeros(n, dtype=bool)])
        self.colour_median = np.concatenate([self.colour_median, np.full((n, SIGNATURE_SIZE), np.nan)])
        return np.arange(start, start + n)

    def keep(self, mask: np.ndarray) -> list[str]:
        """Keep the rows where ``mask`` is True; returns the ids removed."""
        if mask.all():
            return []
        removed = [i for i, k in zip(self.ids, mask) if not k]
        for name in _ROW_LISTS:
            setattr(self, name, [e for e, k in zip(getattr(self, name), mask) if k])
        for name in _ROW_ARRAYS:
            setattr(self, name, getattr(self, name)[mask])
        return removed

    def append_rows(self, source: TrackTable, rows: np.ndarray) -> None:
        """Append copies of ``source``'s tracks at ``rows`` (same parameters), in that order."""
        if len(rows) == 0:
            return
        for name in _ROW_LISTS:
            getattr(self, name).extend(getattr(source, name)[int(r)] for r in rows)
        for name in _ROW_ARRAYS:
            setattr(self, name, np.concatenate([getattr(self, name), getattr(source, name)[rows]]))

    def take_over(self, lost: int, young: int, source: TrackTable | None = None) -> str:
        """The track at row ``young`` becomes the one at row ``lost`` of ``source`` (default: this
        table; re-identified: the same person): it takes that track's id, birth, confirmation and
        hits; returns the young track's old id. The caller then removes row ``lost``."""
        src = self if source is None else source
        old = self.ids[young]
        self.ids[young] = src.ids[lost]
        self.born_ns[young] = src.born_ns[lost]
        self.confirmed[young] |= src.confirmed[lost]
        self.hits[young] += src.hits[lost]
        self.whole_hits[young] += src.whole_hits[lost]
        # the older views' heights and colours stay the person's, the newest kept when the ring is full
        self.heights[young], self.height_count[young] = _merged_ring(
            src.heights[lost], src.height_count[lost], self.heights[young], self.height_count[young]
        )
        self.colours[young], self.colour_count[young] = _merged_ring(
            src.colours[lost], src.colour_count[lost], self.colours[young], self.colour_count[young]
        )
        self._refresh_colour_median(np.array([young]))
        return old

    def clear(self) -> list[str]:
        return self.keep(np.zeros(len(self), dtype=bool))

    def snapshot(self, stamp_ns: int, positions: np.ndarray | None = None) -> tuple[TrackedPerson, ...]:
        """The tracks as output records; ``positions`` (n, 2) overrides the filtered positions."""
        if not len(self):
            return ()
        pos = (self.state[:, :2] if positions is None else positions).tolist()
        vel = self.state[:, 2:].tolist()
        theta = angles(self.facing).tolist()
        age = ((stamp_ns - self.born_ns) / NS_PER_S).tolist()
        since = ((stamp_ns - self.last_hit_ns) / NS_PER_S).tolist()
        hits = self.hits.tolist()
        confirmed = self.confirmed.tolist()
        has_facing = self.has_facing.tolist()
        seeable = self.seeable.tolist()
        in_view = self.in_view.tolist()
        return tuple(
            TrackedPerson(
                self.ids[i],
                pos[i][0],
                pos[i][1],
                vel[i][0],
                vel[i][1],
                theta[i] if has_facing[i] else None,
                age[i],
                hits[i],
                confirmed[i],
                since[i],
                self.measured_index[i],
                self.external_ids[i],
                in_view[i],
                seeable[i],
            )
            for i in range(len(self))
        )


# Per-row state: the lists and arrays that ``keep`` and ``append_rows`` carry row by row.
_ROW_LISTS = ("ids", "external_ids", "measured_index")
_ROW_ARRAYS = (
    "state",
    "cov",
    "born_ns",
    "last_hit_ns",
    "facing_ns",
    "hits",
    "whole_hits",
    "misses",
    "missed_in_view_s",
    "in_view",
    "seeable",
    "confirmed",
    "facing",
    "has_facing",
    "heights",
    "height_count",
    "colours",
    "colour_count",
    "colour_pending",
    "colour_median",
)


def _in_order(ring: np.ndarray, count: int) -> np.ndarray:
    """The samples of one ring buffer (``ring`` (size, ...), ``count`` written so far), oldest first."""
    size = len(ring)
    if count <= size:
        return ring[:count]
    start = count % size
    return np.concatenate([ring[start:], ring[:start]])


def _merged_ring(old: np.ndarray, old_count: int, new: np.ndarray, new_count: int) -> tuple[np.ndarray, int]:
    """One ring buffer holding the samples of ``old`` and then those of ``new`` (the newest kept),
    with its count."""
    samples = np.concatenate([_in_order(old, int(old_count)), _in_order(new, int(new_count))])[-len(old) :]
    ring = np.full_like(old, np.nan)
    ring[: len(samples)] = samples
    return ring, len(samples)


def nan_median_over_samples(rings: np.ndarray) -> np.ndarray:
    """(k, entries) the median over axis 1 of ``rings`` (k, samples, entries), NaNs left out, NaN
    where an entry has no sample: ``np.nanmedian``'s result at a fraction of its cost (it goes
    through masked arrays), since a sort puts the NaNs last."""
    ordered = np.sort(rings, axis=1)
    count = np.isfinite(rings).sum(axis=1)  # (k, entries)
    lo = np.maximum(count - 1, 0) // 2
    hi = count // 2
    low = np.take_along_axis(ordered, lo[:, None, :], axis=1)[:, 0, :]
    high = np.take_along_axis(ordered, np.minimum(hi, rings.shape[1] - 1)[:, None, :], axis=1)[:, 0, :]
    out: np.ndarray = np.where(count > 0, 0.5 * (low + high), np.nan)
    return out
