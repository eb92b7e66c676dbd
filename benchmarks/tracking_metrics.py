"""Identity-over-time scores of published people and groups against a synthetic truth.

Why here: the tracking issue's targets are stated as counts a new user could make by watching the
demo (partition changes, how often a person keeps one published id), beside the standard
multi-object-tracking scores (IDF1, ID switches, MOTA, computed by the maintained ``motmetrics``
package rather than re-implemented). Everything works on ``TrackedFrame`` records, which hold the
truth and the published output of one frame in one coordinate frame, so the same code scores the
pipeline with and without tracking.

Counting rules (fixed before any measurement):

- people: a published person is matched to a true actor when their floor positions are within
  ``MATCH_M`` (0.5 m), one to one, by minimal total distance (``scipy.optimize.linear_sum_assignment``);
  motmetrics uses the same distances with the same 0.5 m gate;
- ``kept_id_fraction``: for each actor, the frames in which it is visible; in each, the published
  id matched to it (none when unmatched); the actor's most frequent published id; the fraction
  of all actor-frames that carry their actor's most frequent id (unmatched frames count against it);
- ``partition_changes``: frames whose set of groups (two or more members, as sets of ids) differs
  from the previous frame's;
- groups: a published group matches a true group when, with its members mapped to actors by the
  person matches, ``|g ∩ d| / max(|g|, |d|) >= 2/3`` (Setti's T=2/3), one to one by largest overlap;
  a true group is followed by its key (``TrackedFrame.truth_group_keys``); its group-id switches are
  the changes of matched published id between the frames in which it is matched (true groups never
  matched have no such count: they are the difference ``true_groups - len(switches)``); a published id is
  a false birth when its group never matches a true group in any frame it is published in; the
  formation delay of a true group that forms during the run is the time from its first frame to
  its first matched frame (groups never matched are counted apart).
"""

from __future__ import annotations

import itertools
import math
import statistics
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

MATCH_M = 0.5
GROUP_MATCH = 2.0 / 3.0

XY = tuple[float, float]


@dataclass(frozen=True)
class TrackedFrame:
    """One frame: the truth and what was published, positions in one coordinate frame (metres).

    ``truth_groups[k]`` has the identity ``truth_group_keys[k]`` (the same key in every frame the
    true group lasts); ``groups`` maps each published group id to its members (published ids).
    """

    t_s: float
    truth: Mapping[str, XY]
    truth_groups: Sequence[Sequence[str]]
    truth_group_keys: Sequence[str]
    people: Mapping[str, XY]
    groups: Mapping[str, Sequence[str]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if len(self.truth_groups) != len(self.truth_group_keys):
            raise ValueError(f"frame at {self.t_s} s: {len(self.truth_groups)} true groups but {len(self.truth_group_keys)} keys")


def match_people(truth: Mapping[str, XY], people: Mapping[str, XY], max_m: float = MATCH_M) -> dict[str, str]:
    """Published id -> actor id, one to one within ``max_m``, by minimal total distance."""
    if not truth or not people:
        return {}
    t_ids, p_ids = list(truth), list(people)
    d = np.array([[math.dist(people[p], truth[t]) for t in t_ids] for p in p_ids])
    cost = np.where(d <= max_m, d, 1e6)
    rows, cols = linear_sum_assignment(cost)
    return {p_ids[r]: t_ids[c] for r, c in zip(rows, cols) if d[r, c] <= max_m}


@dataclass(frozen=True)
class PersonScores:
    idf1: float
    id_switches: int
    mota: float
    kept_id_fraction: float
    actors: int
    actor_frames: int


def person_scores(frames: Sequence[TrackedFrame], max_m: float = MATCH_M) -> PersonScores:
    """IDF1, ID switches and MOTA (motmetrics, 0.5 m gate on floor distance) and the issue's
    kept-id fraction."""
    import motmetrics as mm  # a benchmark/test dependency, imported where it is used

    numbers: dict[str, int] = {}

    def number(key: str) -> int:  # motmetrics wants numeric ids
        return numbers.setdefault(key, len(numbers))

    acc = mm.MOTAccumulator(auto_id=True)
    per_actor: dict[str, list[str | None]] = {}
    for f in frames:
        t_ids, p_ids = list(f.truth), list(f.people)
        d = np.full((len(t_ids), len(p_ids)), np.nan)
        for i, t in enumerate(t_ids):
            for j, p in enumerate(p_ids):
                dist = math.dist(f.truth[t], f.people[p])
                if dist <= max_m:
                    d[i, j] = dist
        acc.update([number("t:" + t) for t in t_ids], [number("p:" + p) for p in p_ids], d)
        got = {a: p for p, a in match_people(f.truth, f.people, max_m).items()}
        for a in t_ids:
            per_actor.setdefault(a, []).append(got.get(a))
    summary = mm.metrics.create().compute(acc, metrics=["idf1", "num_switches", "mota"], name="all")
    kept = sum(max(Counter(i for i in ids if i is not None).values(), default=0) for ids in per_actor.values())
    total = sum(len(ids) for ids in per_actor.values())
    return PersonScores(
        idf1=float(summary["idf1"].iloc[0]),
        id_switches=int(summary["num_switches"].iloc[0]),
        mota=float(summary["mota"].iloc[0]),
        kept_id_fraction=kept / total if total else 1.0,
        actors=len(per_actor),
        actor_frames=total,
    )


def visible_run_ceiling(frames: Sequence[TrackedFrame], max_gap_s: float) -> float:
    """The kept-id fraction a tracker without re-identification could reach at best: each actor's
    visible frames split where it is out of view for more than ``max_gap_s`` (a track cannot
    survive that), the longest piece counted, over all actor-frames."""
    seen: dict[str, list[float]] = {}
    for f in frames:
        for a in f.truth:
            seen.setdefault(a, []).append(f.t_s)
    best = total = 0
    for times in seen.values():
        longest = run = 1
        for before, after in itertools.pairwise(times):
            run = run + 1 if after - before <= max_gap_s + 1e-9 else 1
            longest = max(longest, run)
        best += longest
        total += len(times)
    return best / total if total else 1.0


def partition_changes(partitions: Sequence[Sequence[Sequence[str]]]) -> int:
    """How many frames' groups (of two or more, as sets of ids) differ from the previous frame's."""
    sets = [frozenset(frozenset(g) for g in groups if len(g) >= 2) for groups in partitions]
    return sum(1 for a, b in itertools.pairwise(sets) if a != b)


def match_groups(frame: TrackedFrame, to_actor: Mapping[str, str], threshold: float = GROUP_MATCH) -> dict[str, str]:
    """Published group id -> true group key, one to one by overlap, where the overlap passes
    Setti's criterion at ``threshold``."""
    truth = [frozenset(g) for g in frame.truth_groups]
    found = {gid: frozenset(to_actor.get(m, f"unmatched:{m}") for m in members) for gid, members in frame.groups.items()}
    if not truth or not found:
        return {}
    gids = list(found)
    score = np.array([[len(found[g] & t) / max(len(found[g]), len(t)) for t in truth] for g in gids])
    rows, cols = linear_sum_assignment(-score)
    eps = 1e-9
    return {gids[r]: frame.truth_group_keys[c] for r, c in zip(rows, cols) if score[r, c] >= threshold - eps}


@dataclass(frozen=True)
class GroupScores:
    partition_changes: int
    truth_partition_changes: int
    minutes: float
    switches_per_true_group: list[int]  # of the true groups matched at least once
    true_groups: int
    formation_delays_s: list[float]
    formed_never_published: int
    false_births: int
    published_ids: int

    @property
    def median_switches(self) -> float:
        return float(statistics.median(self.switches_per_true_group)) if self.switches_per_true_group else 0.0

    @property
    def false_births_per_min(self) -> float:
        return self.false_births / self.minutes if self.minutes > 0 else 0.0


def group_scores(frames: Sequence[TrackedFrame], max_m: float = MATCH_M) -> GroupScores:
    """The group-level figures of the module docstring over ``frames`` (in time order)."""
    if not frames:
        raise ValueError("group_scores: no frames")
    matched_ids: dict[str, list[str]] = {}  # true key -> published id in each frame it was matched
    first_seen: dict[str, float] = {}
    first_matched: dict[str, float] = {}
    ever_matched: set[str] = set()
    published: set[str] = set()
    for f in frames:
        to_actor = match_people(f.truth, f.people, max_m)
        for key in f.truth_group_keys:
            first_seen.setdefault(key, f.t_s)
        published.update(f.groups)
        for gid, key in match_groups(f, to_actor).items():
            matched_ids.setdefault(key, []).append(gid)
            first_matched.setdefault(key, f.t_s)
            ever_matched.add(gid)
    start = frames[0].t_s
    formed = [k for k, t in first_seen.items() if t > start]  # formed during the run, not already there
    delays = [first_matched[k] - first_seen[k] for k in formed if k in first_matched]
    switches = [sum(1 for a, b in itertools.pairwise(ids) if a != b) for ids in matched_ids.values()]
    dt = (frames[-1].t_s - start) / max(len(frames) - 1, 1)
    return GroupScores(
        partition_changes=partition_changes([list(f.groups.values()) for f in frames]),
        truth_partition_changes=partition_changes([f.truth_groups for f in frames]),
        minutes=(frames[-1].t_s - start + dt) / 60.0,
        switches_per_true_group=switches,
        true_groups=len(first_seen),
        formation_delays_s=delays,
        formed_never_published=sum(1 for k in formed if k not in first_matched),
        false_births=len(published - ever_matched),
        published_ids=len(published),
    )


__all__ = [
    "GroupScores",
    "PersonScores",
    "TrackedFrame",
    "group_scores",
    "match_groups",
    "match_people",
    "partition_changes",
    "person_scores",
    "visible_run_ceiling",
]
