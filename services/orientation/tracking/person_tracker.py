"""Person tracks on the floor plane: ids that stay with a person across frames and short occlusions.

Per frame (``update``): check the stamp (``frame_clock``), screen the measurements
(``measurement.screen``), move every track to the frame's time with its constant-velocity Kalman
filter, pair tracks with measurements by gated assignment (``association``), correct the paired
tracks, smooth their facing, let the unpaired ones coast, remove those that coasted too long and
start a tentative track for each unpaired measurement. A track is confirmed after ``min_hits``
measurements; a service publishes confirmed tracks (``TrackingResult.confirmed``).

Nothing in a frame makes ``update`` raise: an unusable frame or measurement is skipped or dropped
and the cause comes back in ``TrackingResult.reasons``.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np

from common.colour_signature import SIGNATURE_SIZE
from common.frame_clock import NS_PER_S, FrameClock
from services.orientation.tracking.association import ColourEvidence, assign
from services.orientation.tracking.gallery import Gallery
from services.orientation.tracking.measurement import MeasuredPerson, screen
from services.orientation.tracking.params import TrackerParams
from services.orientation.tracking.reidentify import MIN_LOST_COLOUR_SAMPLES, duplicate_pairs, reid_pairs
from services.orientation.tracking.result import TrackedPerson, TrackingResult
from services.orientation.tracking.track_table import TrackTable
from services.orientation.tracking.visibility import TrackView

# One counter for the whole process: two trackers in one process (two robots) never hand out the
# same id, and a reset tracker never gives an old id to a new person.
_TRACK_NUMBERS = itertools.count(1)


def new_track_id() -> str:
    """A track id never handed out before in this process ("t1", "t2", ...)."""
    return f"t{next(_TRACK_NUMBERS)}"


class PersonTracker:
    """Tracks people from per-frame measurements; see the module docstring for one frame's steps."""

    def __init__(self, params: TrackerParams | None = None) -> None:
        self.params = params or TrackerParams()
        self._table = TrackTable(self.params)
        self._gallery = Gallery(self.params)
        self._clock = FrameClock(self.params.max_time_jump_s)
        self._last_tracks: tuple[TrackedPerson, ...] = ()

    @property
    def tracks(self) -> tuple[TrackedPerson, ...]:
        """The tracks as of the last accepted frame."""
        return self._last_tracks

    def reset(self, reason: str) -> TrackingResult:
        """End every track (e.g. on a pose jump the caller detected); the next frame starts afresh."""
        ended = tuple(self._table.clear())
        self._gallery.clear()  # positions from before a reset (a pose jump) mean nothing now
        self._last_tracks = ()
        return TrackingResult(self._clock.last_stamp_ns, (), ended, (f"{reason}: tracks reset",), skipped=False)

    def update(self, stamp_ns: int, people: Sequence[MeasuredPerson], view: TrackView | None = None) -> TrackingResult:
        """Advance the tracks to ``stamp_ns`` (ns) with this frame's measured people.

        ``view`` says where the camera could see this frame (``visibility.TrackView``, in the
        tracks' frame): a confirmed track missed where it could not be seen (out of view, behind a
        nearer person) survives up to ``unseen_max_age_s``; one missed where it could be seen, up
        to ``max_age_s``. Without a view every miss counts as seen.
        """
        verdict = self._clock.advance(stamp_ns)
        reasons: list[str] = [verdict.reason] if verdict.reason else []
        if verdict.action == "skip":
            return TrackingResult(stamp_ns, self._last_tracks, (), tuple(reasons), skipped=True)
        stamp_ns = verdict.stamp_ns  # a Python int from here on
        table = self._table
        ended: list[str] = []
        if verdict.action == "reset":
            ended = table.clear()
            self._gallery.clear()
        kept, bad = screen(people, stamp_ns)
        reasons.extend(bad)

        if not kept and len(table):
            reasons.append(f"frame {stamp_ns}: no measured people: {len(table)} track(s) coast")
        table.predict(verdict.dt_s)
        z = np.array([[m.x, m.y] for m in kept], dtype=np.float64).reshape(-1, 2)
        prm = self.params
        # Per-measurement variance: a person cut off by the image's border is placed less well.
        base_var = prm.measurement_std_m**2
        edge_var = max(prm.edge_measurement_std_m**2, base_var)
        var = np.array([edge_var if m.at_image_edge else base_var for m in kept], dtype=np.float64)
        extra = var - base_var if edge_var > base_var else None  # their gate widens with their noise
        # Heights of people cut off at the image's side are not used (the box may have lost the head's top).
        measured_h = np.array(
            [m.height_m if m.height_m is not None and not m.at_image_edge else np.nan for m in kept], dtype=np.float64
        )
        signatures = np.array(
            [
                m.colours if m.colours is not None and (prm.edge_colours or not m.at_image_edge) else (np.nan,) * SIGNATURE_SIZE
                for m in kept
            ],
            dtype=np.float64,
        ).reshape(-1, SIGNATURE_SIZE)
        # A track unseen for a while is judged by its colours until a view with colours agrees with
        # them: a turning robot sees everyone first cut off at the image's side, without colours,
        # and such a view may pair a lost track with someone else.
        table.colour_pending |= (stamp_ns - table.last_hit_ns) / NS_PER_S >= prm.lost_after_s
        colours = None
        if (prm.pairing_colour_gate > 0 or prm.pairing_colour_cost_cap > 0) and len(table) and np.isfinite(signatures).any():
            gated = table.colour_pending if prm.pairing_colour_gate > 0 else np.zeros(len(table), dtype=bool)
            rows_used = np.arange(len(table)) if prm.pairing_colour_cost_cap > 0 else np.nonzero(gated)[0]
            if len(rows_used):
                track_sig = np.full((len(table), SIGNATURE_SIZE), np.nan)
                track_sig[rows_used] = table.colour_estimate(rows_used, MIN_LOST_COLOUR_SAMPLES)
                colours = ColourEvidence(
                    track_sig, signatures, gated, prm.pairing_colour_gate, prm.colour_std, prm.pairing_colour_cost_cap
                )
        heights = None
        if prm.height_gate_m > 0:
            # Only a track unseen for a while is judged by height: one seen a moment ago is where
            # its position says, and one odd box (a raised arm, an occluder) must not cut it off.
            track_h = table.height_estimate()
            track_h[(stamp_ns - table.last_hit_ns) / NS_PER_S < prm.lost_after_s] = np.nan
            heights = (track_h, measured_h, prm.height_std_m, prm.height_gate_m)
        a = assign(
            table.state[:, :2], table.innovation_covariance(), z, prm.gate_chi2, prm.gate_max_distance_m, extra, heights, colours
        )

        rows = np.array([r for r, _ in a.matches], dtype=np.int64)
        cols = [c for _, c in a.matches]
        whole = np.array([0 if m.at_image_edge else 1 for m in kept], dtype=np.int64)
        table.correct(rows, z[cols], stamp_ns, var[cols], whole[cols])
        table.add_heights(rows, measured_h[cols])
        table.add_colours(rows, signatures[cols])
        table.colour_pending[rows[np.isfinite(signatures[cols]).any(axis=1)]] = False
        for r in range(len(table)):
            table.measured_index[r] = None
        for r, c in a.matches:
            table.measured_index[r] = kept[c].input_index
            table.external_ids[r] = kept[c].external_id
        with_facing = [(r, kept[c]) for r, c in a.matches if kept[c].theta is not None]
        if with_facing:
            table.update_facing(
                np.array([r for r, _ in with_facing]),
                np.array([m.theta for _, m in with_facing]),
                np.array([m.confidence for _, m in with_facing]),
                stamp_ns,
            )

        if a.unmatched_tracks:
            missed = np.array(a.unmatched_tracks, dtype=np.int64)
            table.misses[missed] += 1
            in_view = np.ones(len(missed), dtype=bool)
            seen = in_view
            if view is not None:
                in_view = view.in_field_of_view(table.state[missed, :2])
                seen = in_view & ~view.occluded(table.state[missed, :2], z)
            table.missed_in_view_s[missed[seen]] += verdict.dt_s
            table.in_view[missed] = in_view
            table.seeable[missed] = seen
            table.damp_velocity(missed[~seen], verdict.dt_s)  # a detector miss in plain view: the walker walks on
        unseen_s = (stamp_ns - table.last_hit_ns) / NS_PER_S
        alive = (
            (table.missed_in_view_s <= prm.max_age_s + 1e-9)
            & (unseen_s <= max(prm.unseen_max_age_s, prm.max_age_s))
            & (table.confirmed | (table.misses <= prm.tentative_max_misses))
        )
        self._gallery.remember(table, np.nonzero(~alive)[0])
        self._gallery.forget_older(stamp_ns)
        ended.extend(table.keep(alive))

        born = [kept[c] for c in a.unmatched_measurements]
        new_rows = table.add(
            [new_track_id() for _ in born],
            z[list(a.unmatched_measurements)],
            stamp_ns,
            [m.external_id for m in born],
            np.sqrt(var[list(a.unmatched_measurements)]),
            whole[list(a.unmatched_measurements)],
        )
        table.add_heights(new_rows, measured_h[list(a.unmatched_measurements)])
        table.add_colours(new_rows, signatures[list(a.unmatched_measurements)])
        for r, m in zip(new_rows.tolist(), born):
            table.measured_index[r] = m.input_index
        born_facing = [(r, m) for r, m in zip(new_rows.tolist(), born) if m.theta is not None]
        if born_facing:
            table.update_facing(
                np.array([r for r, _ in born_facing]),
                np.array([m.theta for _, m in born_facing]),
                np.array([m.confidence for _, m in born_facing]),
                stamp_ns,
            )

        merges = reid_pairs(table, stamp_ns, prm)
        merged = {row for pair in merges for row in pair}
        merges += [p for p in duplicate_pairs(table, stamp_ns, prm) if p[0] not in merged and p[1] not in merged]
        taken = {row for pair in merges for row in pair}
        ended.extend(self._gallery.give_back(table, self._gallery.pairs(table, stamp_ns, taken)))
        if merges:
            ended.extend(table.take_over(lost, young) for lost, young in merges)
            gone = np.ones(len(table), dtype=bool)
            gone[[lost for lost, _ in merges]] = False
            table.keep(gone)

        self._last_tracks = table.snapshot(stamp_ns)
        return TrackingResult(stamp_ns, self._last_tracks, tuple(ended), tuple(reasons))
