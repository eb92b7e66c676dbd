"""Group tracks: a group keeps its id across frames, brief misses and a change of some members.

Each frame's groups (tuples of member track ids, from the grouping step run on tracked people) are
matched to the live group tracks by the Jaccard overlap of their members, |a & b| / |a | b|, with
the Hungarian solver (``scipy.optimize.linear_sum_assignment`` on 1 - Jaccard); a pair below
``min_jaccard`` is never matched. A matched track takes the frame's members (so a group of four
that loses one keeps its id: Jaccard 3/4), an unmatched group starts a new track with a new id, and
a track unseen for more than ``dropout_s`` dissolves (``absent_dropout_s`` while the frame lacks its
members: a group out of view keeps its id until it is back). A track is confirmed once it has been seen
over ``confirm_s`` (first to last sighting), so that a one-frame grouping error is never published
as a group.

Holding (``hold_s``, ``member_hold_s``; 0 = off): a grouping method run frame by frame flickers at
the margin (a member at the back of a formation drops out of its group for a frame, a pair is
found in every other frame), and each flicker changes the published partition twice. A confirmed
track missed in a frame stays published (``GroupTrack.held``) with its last members for up to
``hold_s`` after its last sighting; a member missing from its track's group stays a member for up
to ``member_hold_s`` after it was last seen in it. Either only with people who are in this frame
(``present``) and in no group found in it: a hold never puts one person in two groups, nor
publishes someone the frame does not have. The other way, a newcomer found in a confirmed group
becomes a published member once found in it for ``member_confirm_s`` (a passer-by grouped with it
for a frame or two never joins it).

Out of view (``absent_dropout_s``): a confirmed track whose members the frame lacks (the robot
turned away, they are hidden) keeps its id while the person tracker keeps theirs, and its members
gone from the frame still count when the frame's groups are matched to it, so the group seen again
continues its track, confirmed at once.

Standing only (``max_member_speed_mps``; 0 = off): a conversational group (an F-formation) stands
still, so a person whose track moves faster than this (``speeds``, from the person tracker's
velocity) is in no group this frame: dropped from the frame's groups before matching and never held.
The grouping method looks at one frame's positions and facings, so it groups two walkers who pass
close, or a walker crossing in front of a group, or the member who is walking away; those are most
of its false groups on the demo world.

Like the person trackers, ``update`` never raises on a frame: a stamp not newer than the last is
skipped, a jump of more than ``max_time_jump_s`` resets the tracks, and malformed groups (fewer than
two distinct members, a member already in another group of the frame) are dropped, each with a
reason. The stamp checks are the person trackers' own (``common.frame_clock``).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field, fields

import numpy as np
from scipy.optimize import linear_sum_assignment

from common.frame_clock import NS_PER_S, FrameClock

_FORBIDDEN = 1.0e9  # cost of a pair below min_jaccard: finite, so the solver accepts the matrix

# One counter per process: a group id is never handed out twice, even across trackers or resets.
_GROUP_NUMBERS = itertools.count(1)


def new_group_id() -> str:
    """A group id never handed out before in this process ("g1", "g2", ...)."""
    return f"g{next(_GROUP_NUMBERS)}"


@dataclass(frozen=True)
class GroupTrackerParams:
    """Parameters of ``GroupTracker``; defaults chosen on validation worlds of the continuous demo
    (seeds 10-14, robot still and turning; services/orientation/tracking/README.md).

    - ``min_jaccard``: least member overlap, in [0, 1], for a frame's group to continue a track
      (0.5: a group of three that swaps one member, 2/4, still continues; a pair that swaps one,
      1/3, does not).
    - ``confirm_s``: seconds from a track's first to its last sighting before it is confirmed.
    - ``dropout_s``: seconds a track may go unseen before it dissolves.
    - ``max_time_jump_s``: a frame newer than the last by more than this resets every track.
    - ``hold_s``: seconds a confirmed track missed in a frame stays published with its last members
      (those present and in no group found in the frame); 0: a track is published only when seen.
    - ``member_hold_s``: seconds a member missing from its track's group stays a published member
      (while present and in no other group found in the frame); 0: members are the frame's own.
    - ``tentative_dropout_s``: seconds a track not yet confirmed may go unseen before it dissolves
      (at most ``dropout_s``): a grouping that flickers (a pair split off a group every few
      frames) would otherwise keep its tentative track alive across the gaps until it is "seen
      over ``confirm_s``" and published.
    - ``max_member_speed_mps``: a person whose tracked speed (m/s) is above this is in no group
      this frame (dropped from the frame's groups, never held); 0: speeds are not looked at.
    - ``absent_dropout_s``: seconds a confirmed track may go unseen while the frame has fewer than
      two of its members (they are out of view or hidden; the person tracker keeps their ids, for
      up to its ``unseen_max_age_s``), and as long its members gone from the frame still count
      when the frame's groups are matched to it: when they are back and grouped again the group
      keeps its id and is published at once. Never less than ``dropout_s``.
    - ``member_confirm_s``: seconds a newcomer must be found in a confirmed group, frame after frame,
      before it is published as a member (``member_hold_s`` is the same delay the other way); 0: at once.
      Never more than ``confirm_s``: joining a group takes no more evidence than forming one.
    """

    min_jaccard: float = 0.5
    confirm_s: float = 0.5
    dropout_s: float = 1.5
    max_time_jump_s: float = 2.0
    hold_s: float = 1.0
    member_hold_s: float = 1.5
    tentative_dropout_s: float = 0.1
    max_member_speed_mps: float = 0.5
    absent_dropout_s: float = 30.0
    member_confirm_s: float = 0.2

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0):
                raise ValueError(f"GroupTrackerParams.{f.name}: must be a finite number >= 0, got {v!r}")
        if not 0.0 < self.min_jaccard <= 1.0:
            raise ValueError(f"GroupTrackerParams.min_jaccard: must be in (0, 1], got {self.min_jaccard!r}")
        if self.max_time_jump_s == 0:
            raise ValueError("GroupTrackerParams.max_time_jump_s: must be > 0, got 0")


@dataclass(frozen=True)
class GroupTrack:
    """One live group track after a frame.

    ``members`` are those of its last sighting plus any held members; ``input_index`` is the index
    of the frame's group that continued it, or None when it was not seen in this frame; ``held``:
    not seen in this frame but published all the same (``hold_s``), with ``members`` those of its
    last members the frame has. ``published``: what a service lists this frame, as a group if
    ``confirmed``, else as tentative. The published tracks' ``members`` are disjoint: a tentative
    track seen in the frame lists only its members that no confirmed track holds, and is not
    published when fewer than two are left.
    """

    group_id: str
    members: tuple[str, ...]
    first_seen_ns: int
    last_seen_ns: int
    age_s: float
    confirmed: bool
    input_index: int | None
    held: bool = False
    published: bool = False

    @property
    def seen_now(self) -> bool:
        return self.input_index is not None


@dataclass(frozen=True)
class GroupTrackingResult:
    """The group tracks after one frame, the ids dissolved in it, and one reason line per unusual event."""

    stamp_ns: object
    groups: tuple[GroupTrack, ...]
    dissolved: tuple[str, ...]
    reasons: tuple[str, ...]
    skipped: bool = False

    def confirmed(self) -> tuple[GroupTrack, ...]:
        return tuple(g for g in self.groups if g.confirmed)


@dataclass
class _Track:
    group_id: str
    members: tuple[str, ...]
    first_seen_ns: int
    last_seen_ns: int
    confirmed: bool
    member_seen_ns: dict[str, int] = field(default_factory=dict)  # member -> last frame it was seen in this group
    joining_ns: dict[str, int] = field(default_factory=dict)  # newcomer to a confirmed track -> first frame of its run in it
    away_ns: dict[str, int] = field(default_factory=dict)  # member of a confirmed track gone from the frame -> when


def jaccard_matrix(a: Sequence[frozenset[str]], b: Sequence[frozenset[str]]) -> np.ndarray:
    """(len(a), len(b)) Jaccard overlaps, from member incidence matrices (one matrix product, not a loop of set operations)."""
    universe = {m: k for k, m in enumerate(sorted(set().union(*a, *b)))}
    ia = np.zeros((len(a), len(universe)))
    ib = np.zeros((len(b), len(universe)))
    for row, s in enumerate(a):
        ia[row, [universe[m] for m in s]] = 1.0
    for row, s in enumerate(b):
        ib[row, [universe[m] for m in s]] = 1.0
    inter = ia @ ib.T
    union = ia.sum(1)[:, None] + ib.sum(1)[None, :] - inter
    return inter / np.maximum(union, 1.0)


def moving_people(speeds: Mapping[str, float] | None, max_speed_mps: float) -> set[str]:
    """Ids whose speed is above ``max_speed_mps`` (none when it is 0 or there are no speeds);
    a speed that is not a finite number counts as standing (no evidence of walking)."""
    if not speeds or max_speed_mps <= 0:
        return set()
    out = set()
    for pid, v in speeds.items():
        try:
            fast = math.isfinite(float(v)) and float(v) > max_speed_mps
        except (TypeError, ValueError):
            fast = False
        if fast:
            out.add(pid)
    return out


def screen_groups(groups: object, stamp_ns: int) -> tuple[list[tuple[int, tuple[str, ...]]], list[str]]:
    """The frame's usable groups as (index, sorted distinct members), and a reason for each one dropped."""
    try:
        items = list(groups)  # type: ignore[call-overload]
    except TypeError:
        return [], [
            f"frame {stamp_ns}: groups must be a sequence of member-id sequences, got {type(groups).__name__}: "
            "frame treated as empty"
        ]
    reasons: list[str] = []
    kept: list[tuple[int, tuple[str, ...]]] = []
    owner: dict[str, int] = {}
    for i, g in enumerate(items):
        where = f"frame {stamp_ns} group {i}"
        if isinstance(g, (str, bytes)) or not isinstance(g, Sequence | set | frozenset):
            reasons.append(f"{where}: not a sequence of member ids ({type(g).__name__}): dropped")
            continue
        if not all(isinstance(m, str) for m in g):
            reasons.append(f"{where}: member ids must be strings, got {list(g)!r}: dropped")
            continue
        members = tuple(sorted(set(g)))
        if len(members) < len(g):
            reasons.append(f"{where}: repeated member ids in {list(g)!r}: counted once")
        if len(members) < 2:
            reasons.append(f"{where}: fewer than two distinct members {list(members)!r}: dropped")
            continue
        shared = [m for m in members if m in owner]
        if shared:
            reasons.append(f"{where}: member(s) {shared} already in group {owner[shared[0]]}: dropped")
            continue
        for m in members:
            owner[m] = i
        kept.append((i, members))
    return kept, reasons


class GroupTracker:
    """Stable group ids over time; see the module docstring."""

    def __init__(self, params: GroupTrackerParams | None = None) -> None:
        self.params = params or GroupTrackerParams()
        self._tracks: list[_Track] = []
        self._clock = FrameClock(self.params.max_time_jump_s, "group tracks")
        self._last_groups: tuple[GroupTrack, ...] = ()

    def reset(self, reason: str) -> GroupTrackingResult:
        dissolved = tuple(t.group_id for t in self._tracks)
        self._tracks = []
        self._last_groups = ()
        return GroupTrackingResult(self._clock.last_stamp_ns, (), dissolved, (f"{reason}: group tracks reset",))

    def update(
        self,
        stamp_ns: int,
        groups: Sequence[Sequence[str]],
        present: Collection[str] | None = None,
        speeds: Mapping[str, float] | None = None,
    ) -> GroupTrackingResult:
        """Advance the group tracks to ``stamp_ns`` (ns) with this frame's groups of member track ids.

        ``present``: the ids of this frame's people; a held group or member must be among them
        (None: anyone may be held). ``speeds``: tracked speed (m/s) per person id, for
        ``max_member_speed_mps`` (a person not in it counts as standing; None: nobody moves).
        """
        previous_ns = self._clock.last_stamp_ns
        verdict = self._clock.advance(stamp_ns)
        reasons = [verdict.reason] if verdict.reason else []
        if verdict.action == "skip":
            return GroupTrackingResult(stamp_ns, self._last_groups, (), tuple(reasons), skipped=True)
        stamp_ns = verdict.stamp_ns  # a Python int from here on
        dissolved: list[str] = []
        if verdict.action == "reset":
            dissolved.extend(t.group_id for t in self._tracks)
            self._tracks = []
        kept, bad = screen_groups(groups, stamp_ns)
        reasons.extend(bad)
        prm = self.params
        moving = moving_people(speeds, prm.max_member_speed_mps)
        if moving:
            kept = [(i, s) for i, s in ((i, tuple(m for m in g if m not in moving)) for i, g in kept) if len(s) >= 2]

        live = [not self._outlived(t, stamp_ns, previous_ns) for t in self._tracks]
        if not all(live):
            dissolved.extend(t.group_id for t, ok in zip(self._tracks, live) if not ok)
            self._tracks = [t for t, ok in zip(self._tracks, live) if ok]
        in_frame = None if present is None else set(present)
        if in_frame is not None:
            self._note_away(in_frame, stamp_ns)
        matched_track_of: dict[int, int] = {}  # position in kept -> track row
        if kept and self._tracks:
            j = jaccard_matrix([frozenset(t.members).union(t.away_ns) for t in self._tracks], [frozenset(m) for _, m in kept])
            allowed = j >= prm.min_jaccard - 1e-12
            rows, cols = linear_sum_assignment(np.where(allowed, 1.0 - j, _FORBIDDEN))
            matched_track_of = {int(c): int(r) for r, c in zip(rows, cols) if allowed[r, c]}
        seen_rows: dict[int, int] = {}  # track row -> input index
        for k, (index, members) in enumerate(kept):
            row = matched_track_of.get(k)
            if row is None:
                continue
            t = self._tracks[row]
            members = self._accepted(t, members, stamp_ns)
            t.away_ns = {m: ns for m, ns in t.away_ns.items() if m not in members}
            for m in members:
                t.member_seen_ns[m] = stamp_ns
            t.members, t.last_seen_ns = members, stamp_ns
            t.confirmed = t.confirmed or (stamp_ns - t.first_seen_ns) / NS_PER_S >= prm.confirm_s
            seen_rows[row] = index
        # People a hold may not claim: members of the groups published this frame. A group not yet
        # confirmed (e.g. two members splitting off for a frame) does not take them from a confirmed one.
        taken = {m for k, (_, members) in enumerate(kept) for m in members if self._confirmed_after(k, matched_track_of)}
        here = in_frame
        if moving:  # a moving person is never held in a group
            here = ({m for t in self._tracks for m in t.members} if here is None else here) - moving
        for row in seen_rows:
            t = self._tracks[row]
            if t.confirmed:
                kept_on = self._held_members(t, stamp_ns, taken, here, set(t.members))
                taken.update(kept_on)  # one person in one group: a later track cannot hold them too
                t.members = tuple(sorted(t.members + kept_on))

        grouped = {m for _, members in kept for m in members}
        for t in self._tracks:  # a member away who is back in another group has left this one
            t.away_ns = {m: ns for m, ns in t.away_ns.items() if m not in grouped}
        survivors: list[tuple[_Track, int | None, tuple[str, ...] | None]] = []
        for row, t in enumerate(self._tracks):
            since_s = (stamp_ns - t.last_seen_ns) / NS_PER_S
            if row in seen_rows:
                survivors.append((t, seen_rows[row], None))
            elif since_s <= self._dropout_s(t, in_frame):
                held = None
                if t.confirmed and since_s <= prm.hold_s:
                    keep = tuple(m for m in t.members if m not in taken and (here is None or m in here))
                    if len(keep) >= 2:
                        held = keep
                        taken.update(keep)
                survivors.append((t, None, held))
            else:
                dissolved.append(t.group_id)
        for k, (index, members) in enumerate(kept):
            if k not in matched_track_of:
                track = _Track(new_group_id(), members, stamp_ns, stamp_ns, prm.confirm_s <= 0, dict.fromkeys(members, stamp_ns))
                survivors.append((track, index, None))
        self._tracks = [t for t, _, _ in survivors]
        self._last_groups = tuple(self._output(t, index, held, taken, stamp_ns) for t, index, held in survivors)
        return GroupTrackingResult(stamp_ns, self._last_groups, tuple(dissolved), tuple(reasons))

    def _note_away(self, in_frame: set[str], stamp_ns: int) -> None:
        """Members of confirmed tracks that the frame lacks (out of view, hidden) still count when
        the frame's groups are matched to the tracks, for ``absent_dropout_s``: a group seen again
        after a turn of the robot, with some of its members still out of view, keeps its id (one
        found in another group of a frame counts no more)."""
        limit_ns = self.params.absent_dropout_s * NS_PER_S
        for t in self._tracks:
            if not t.confirmed:
                continue
            for m in t.members:
                if m not in in_frame:
                    t.away_ns.setdefault(m, stamp_ns)
            t.away_ns = {m: ns for m, ns in t.away_ns.items() if stamp_ns - ns <= limit_ns}

    def _accepted(self, t: _Track, members: tuple[str, ...], stamp_ns: int) -> tuple[str, ...]:
        """The frame's ``members`` of ``t`` that it takes: all of them for a track not yet confirmed;
        for a confirmed one, its members so far and newcomers found in it, frame after frame, for
        ``member_confirm_s`` (a passer-by grouped with it for a few frames never joins it)."""
        # Joining a group never takes more evidence than forming one (confirm_s 0: at once, as per frame).
        wait_s = min(self.params.member_confirm_s, self.params.confirm_s)
        if not t.confirmed or wait_s <= 0:
            t.joining_ns.clear()
            return members
        old = set(t.members)
        t.joining_ns = {m: t.joining_ns.get(m, stamp_ns) for m in members if m not in old}
        out = tuple(m for m in members if m in old or (stamp_ns - t.joining_ns[m]) / NS_PER_S >= wait_s - 1e-9)
        return out if len(out) >= 2 else members

    def _outlived(self, t: _Track, stamp_ns: int, previous_ns: int | None) -> bool:
        """Whether ``t`` ends before this frame's matching (the group seen again is a new one): a
        confirmed track unseen for longer than any dropout (a gap between frames can pass it); a
        tentative one missed in the previous frame and unseen for over ``tentative_dropout_s``. A
        tentative track seen in the previous frame always continues, however long the frame gap
        (at 4 fps every gap is beyond ``tentative_dropout_s``)."""
        prm = self.params
        since_s = (stamp_ns - t.last_seen_ns) / NS_PER_S
        if t.confirmed:
            return since_s > max(prm.dropout_s, prm.absent_dropout_s)
        missed = previous_ns is not None and t.last_seen_ns < previous_ns
        return missed and since_s > min(prm.dropout_s, prm.tentative_dropout_s)

    def _dropout_s(self, t: _Track, in_frame: set[str] | None) -> float:
        """How long ``t`` may go unseen: ``absent_dropout_s`` for a confirmed track of which the
        frame has fewer than two members (out of view, hidden), else ``dropout_s`` or, not yet
        confirmed, ``tentative_dropout_s``."""
        prm = self.params
        if not t.confirmed:
            return min(prm.dropout_s, prm.tentative_dropout_s)
        if in_frame is not None and sum(1 for m in t.members if m in in_frame) < 2:
            return max(prm.dropout_s, prm.absent_dropout_s)
        return prm.dropout_s

    @staticmethod
    def _output(t: _Track, index: int | None, held: tuple[str, ...] | None, taken: set[str], stamp_ns: int) -> GroupTrack:
        """One track's record after the frame; ``taken``: everyone in a confirmed group published in it."""
        members, published = t.members, index is not None or held is not None
        if held is not None:
            members = held
        elif index is not None and not t.confirmed:
            members = tuple(m for m in t.members if m not in taken)  # a confirmed track holds the others
            published = len(members) >= 2
        age_s = (stamp_ns - t.first_seen_ns) / NS_PER_S
        return GroupTrack(
            t.group_id, members, t.first_seen_ns, t.last_seen_ns, age_s, t.confirmed, index, held is not None, published
        )

    def _confirmed_after(self, k: int, matched_track_of: dict[int, int]) -> bool:
        """Whether the frame's ``k``-th usable group belongs to a confirmed track after this frame."""
        row = matched_track_of.get(k)
        return self.params.confirm_s <= 0 if row is None else self._tracks[row].confirmed

    def _held_members(self, t: _Track, stamp_ns: int, taken: set[str], here: set[str] | None, seen: set[str]) -> tuple[str, ...]:
        """Members of ``t`` missing from its group this frame that ``member_hold_s`` keeps (sorted);
        forgets those held too long."""
        hold_s = self.params.member_hold_s
        for m in [m for m, ns in t.member_seen_ns.items() if (stamp_ns - ns) / NS_PER_S > hold_s]:
            del t.member_seen_ns[m]
        if hold_s <= 0:
            return ()
        return tuple(sorted(m for m in t.member_seen_ns if m not in seen and m not in taken and (here is None or m in here)))
