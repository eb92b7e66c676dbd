"""Departed people: expired tracks remembered by their clothing colours, so a person who comes back
after a long absence gets their old id again (long-term re-identification).

A track expires when it was missed where the camera could see it for ``max_age_s`` (the person
walked away from where the track expected them) or went unmeasured for ``unseen_max_age_s`` (a
turning robot looked away for a long time). ``reidentify.reid_pairs`` can no longer give its id
back: the track is gone. The gallery keeps such a track for ``gallery_keep_s`` when it was
confirmed and has colours from at least ``reidentify.MIN_LOST_COLOUR_SAMPLES`` views, as a frozen
row of a second ``TrackTable`` (its last position, its colour and height rings). After each
frame's own re-identification, a young track (born at most ``reid_young_s`` ago and after the
remembered track's last measurement, measured this frame, not merged already) takes the id of
the remembered track whose colours agree (``reidentify.colour_rule``: ``colour_gate``, ``reid_colour_height_gate_m``) within
``gallery_max_distance_m`` of the remembered position, one assignment over all pairs; the entry
then leaves the gallery. Only colours decide here: after that long, where a person stood says little.

Without colours (``colour_gate`` 0) or with ``gallery_keep_s`` 0 nothing is remembered. The gallery
holds at most ``GALLERY_SIZE`` tracks, the most recently departed; a reset of the tracker forgets them.
An id the tracker reported as ended can thus come back.
"""

from __future__ import annotations

import numpy as np

from common.frame_clock import NS_PER_S
from services.orientation.tracking.params import TrackerParams
from services.orientation.tracking.reidentify import (
    MIN_LOST_COLOUR_SAMPLES,
    assigned_pairs,
    colour_rule,
    floor_distances,
    young_rows,
)
from services.orientation.tracking.track_table import TrackTable

# Most departed tracks remembered: a crowd's churn must not make every frame's matching slow.
GALLERY_SIZE = 64


class Gallery:
    """The departed tracks of one ``PersonTracker``; see the module docstring."""

    def __init__(self, params: TrackerParams) -> None:
        self.params = params
        self.table = TrackTable(params)

    @property
    def enabled(self) -> bool:
        return self.params.gallery_keep_s > 0 and self.params.colour_gate > 0

    def __len__(self) -> int:
        return len(self.table)

    def remember(self, tracks: TrackTable, rows: np.ndarray) -> None:
        """Keep the tracks at ``rows`` of ``tracks`` (about to be removed) that qualify."""
        if not self.enabled or len(rows) == 0:
            return
        rows = rows[tracks.confirmed[rows] & (tracks.colour_count[rows] >= MIN_LOST_COLOUR_SAMPLES)]
        self.table.append_rows(tracks, rows)
        excess = len(self.table) - GALLERY_SIZE
        if excess > 0:  # rows are in order of departure: the oldest go
            keep = np.ones(len(self.table), dtype=bool)
            keep[:excess] = False
            self.table.keep(keep)

    def forget_older(self, stamp_ns: int) -> None:
        """Drop the tracks last measured more than ``gallery_keep_s`` before ``stamp_ns``."""
        if len(self.table):
            self.table.keep((stamp_ns - self.table.last_hit_ns) / NS_PER_S <= self.params.gallery_keep_s)

    def clear(self) -> None:
        self.table.clear()

    def pairs(self, tracks: TrackTable, stamp_ns: int, taken: set[int]) -> list[tuple[int, int]]:
        """(gallery row, young row of ``tracks``) pairs: the young track is the departed one's
        person. Rows in ``taken`` (already merged this frame) are left out."""
        if not self.enabled or not len(self.table) or not len(tracks):
            return []
        prm = self.params
        young = young_rows(tracks, stamp_ns, prm, with_colours=True)
        young = np.array([r for r in young if int(r) not in taken], dtype=np.int64)
        if len(young) == 0:
            return []
        gone = np.arange(len(self.table))
        d = floor_distances(self.table.state[:, :2], tracks.state[young, :2])
        dh = np.abs(tracks.height_estimate()[young][None, :] - self.table.height_estimate()[gone][:, None])
        later = tracks.born_ns[young][None, :] > self.table.last_hit_ns[gone][:, None]
        _, allowed, cost = colour_rule(
            self.table.colour_estimate(gone, MIN_LOST_COLOUR_SAMPLES),
            tracks.colour_estimate(young, 1),
            d,
            dh,
            prm,
            prm.gallery_max_distance_m,
        )
        return assigned_pairs(gone, young, allowed & later, cost)

    def give_back(self, tracks: TrackTable, pairs: list[tuple[int, int]]) -> list[str]:
        """Each young track of ``pairs`` takes its departed track's id (``TrackTable.take_over``),
        and those leave the gallery; returns the young tracks' old ids."""
        if not pairs:
            return []
        old = [tracks.take_over(g, young, source=self.table) for g, young in pairs]
        keep = np.ones(len(self.table), dtype=bool)
        keep[[g for g, _ in pairs]] = False
        self.table.keep(keep)
        return old
