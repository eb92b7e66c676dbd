"""The grouper's pure step: a ``growl.people`` payload in, a ``growl.groups`` v2 payload out.

No Zenoh here: ``services/grouper/service.py`` feeds it and publishes what it returns, and the tests
drive it directly. State is kept per robot (``msg.robot``), so one step can serve many robots: each
has its own ``GroupTracker`` (stable group ids, confirmation, dropout) and, in temporal mode, its own
``TemporalGrouping`` filter over the pairs of its tracked people. Published ``groups`` are the
confirmed group tracks seen in the frame; tracks seen but not yet confirmed go to ``tentative``.
"""

from __future__ import annotations

import logging
import math
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from common.messages.groups import MAX_DENSE_PAIR_PEOPLE, GroupEntry, GroupModel, Groups, SparsePairs
from common.messages.people import People
from common.messages.trace import Stage
from common.scene import Frame, Group
from services.grouper.estimator import GroupEstimator
from services.grouper.group_tracking import NS_PER_S, GroupTracker, GroupTrackerParams
from services.grouper.temporal.stream import TemporalGrouping

log = logging.getLogger("growl.grouper")

MAX_ROBOTS = 256  # robots whose state is kept; the one heard from least recently is forgotten beyond it


def describe_estimator(method: str, estimator: GroupEstimator) -> GroupModel:
    """Model identity of a grouping method: GROWL has a model id and weights hash, baselines a
    name-plus-parameters id and an empty hash."""
    return GroupModel(
        method=method, model_id=str(getattr(estimator, "model_id", repr(estimator))), sha256=str(getattr(estimator, "sha256", ""))
    )


@dataclass
class RobotState:
    """What the step remembers about one robot between its frames."""

    tracker: GroupTracker
    temporal: TemporalGrouping | None
    frame_id: str
    last_stamp_ns: int | None = None


@dataclass
class GrouperStep:
    """``step(people, received_ns) -> Groups``; ``incarnation`` identifies this process in traces.

    ``tracking`` sets the group tracker's confirm/dropout parameters; ``None`` is the per-frame mode
    of offline scoring (services/pipeline: independent frames, maybe sharing a stamp): no state, every
    group published at once with its index in the payload as id. The grouper service always tracks
    (services/grouper/cli/serve.py). ``temporal_time_constant_s`` (None = off) turns on the causal
    temporal mode, the pair filter's memory per second.
    """

    method: str
    estimator: GroupEstimator
    incarnation: str = ""
    clock: Callable[[], int] = time.time_ns
    tracking: GroupTrackerParams | None = None
    temporal_time_constant_s: float | None = None

    def __post_init__(self) -> None:
        self.model = describe_estimator(self.method, self.estimator)
        if self.tracking is None and self.temporal_time_constant_s is not None:
            raise ValueError("the temporal mode needs tracking (per-robot state): give GroupTrackerParams")
        self.robots: OrderedDict[str, RobotState] = OrderedDict()

    def state_of(self, robot: str, frame_id: str) -> RobotState:
        """The robot's state; a fresh one when its coordinate frame changed (tracks in another
        frame cannot be matched: e.g. an external tracker's frames between the robot's own)."""
        state = self.robots.get(robot)
        if state is not None and state.frame_id != frame_id:
            log.info("robot %s: frame_id %r after %r: group tracks reset", robot, frame_id, state.frame_id)
            state = None
        if state is None:
            temporal = None
            if self.temporal_time_constant_s is not None:
                temporal = TemporalGrouping(self.estimator, time_constant_s=self.temporal_time_constant_s)
            state = self.robots[robot] = RobotState(GroupTracker(self.tracking or GroupTrackerParams()), temporal, frame_id)
            while len(self.robots) > MAX_ROBOTS:
                gone, _ = self.robots.popitem(last=False)
                log.info("robot %s: state forgotten (more than %d robots)", gone, MAX_ROBOTS)
        self.robots.move_to_end(robot)
        return state

    def _group(self, state: RobotState, frame: Frame, stamp_ns: int) -> tuple[tuple[Group, ...], np.ndarray | None]:
        if len(frame) < 2:  # nobody or one person: no group is possible, and some methods dislike empty graphs
            if state.temporal is not None:
                state.temporal.step(frame)  # forget pairs that are no longer in view
            return (), None
        if state.temporal is not None:
            last = state.last_stamp_ns
            dt_s = None if last is None else (stamp_ns - last) / NS_PER_S
            return state.temporal.step(frame, dt_s)
        return self.estimator.predict_with_probabilities(frame)  # one call: one network pass for both

    def __call__(self, msg: People, received_ns: int) -> Groups:
        frame = msg.to_frame()
        n = len(frame)
        if self.tracking is None:
            return self._per_frame(msg, frame, received_ns)
        state = self.state_of(msg.robot, msg.frame_id)
        last = state.last_stamp_ns
        if last is not None and msg.stamp_ns <= last:
            raise ValueError(f"robot {msg.robot}: frame stamp {msg.stamp_ns} is not newer than the last ({last}): frame skipped")
        if last is not None and (msg.stamp_ns - last) / NS_PER_S > state.tracker.params.max_time_jump_s and state.temporal:
            state.temporal.reset()  # the group tracker resets itself on the same jump
        members, probs = self._group(state, frame, msg.stamp_ns)
        state.last_stamp_ns = msg.stamp_ns
        probs = self._checked(probs, n)
        result = state.tracker.update(msg.stamp_ns, members, frame.ids, _speeds(msg))
        for reason in result.reasons:
            log.info("robot %s: %s", msg.robot, reason)
        entry = _entry_maker(frame, probs)
        confirmed: list[GroupEntry] = []
        tentative: list[GroupEntry] = []
        for track in result.groups:
            if not track.published:
                continue  # coasting through a brief miss: keeps its id, not published unless held
            made = entry(track.group_id, track.members, track.first_seen_ns, track.age_s)
            (confirmed if track.confirmed else tentative).append(made)
        return self._payload(msg, frame, received_ns, probs, tuple(confirmed), tuple(tentative))

    def _checked(self, probs: np.ndarray | None, n: int) -> np.ndarray | None:
        """The method's pair probabilities as float32 (n, n); ``ValueError`` for another shape."""
        if probs is None:
            return None
        out = np.asarray(probs, dtype=np.float32)
        if out.shape != (n, n):
            raise ValueError(f"method {self.method} returned pair probabilities of shape {out.shape} for {n} people")
        return out

    def _per_frame(self, msg: People, frame: Frame, received_ns: int) -> Groups:
        members, probs = self.estimator.predict_with_probabilities(frame) if len(frame) >= 2 else ((), None)
        probs = self._checked(probs, len(frame))
        entry = _entry_maker(frame, probs)
        made = tuple(entry(str(k), tuple(g), msg.stamp_ns, 0.0) for k, g in enumerate(members))
        return self._payload(msg, frame, received_ns, probs, made, ())

    def _payload(
        self,
        msg: People,
        frame: Frame,
        received_ns: int,
        probs: np.ndarray | None,
        confirmed: tuple[GroupEntry, ...],
        tentative: tuple[GroupEntry, ...],
    ) -> Groups:
        n = len(frame)
        dense, sparse = probs, None
        if probs is not None and n > MAX_DENSE_PAIR_PEOPLE:  # bounded on the wire: keep only what is sent
            dense, sparse = None, SparsePairs.from_dense(probs)
        now = self.clock()
        stage = Stage("grouper", self.model.model_id, self.model.sha256, self.incarnation, received_ns, now)
        return Groups(
            robot=msg.robot,
            seq=msg.seq,
            stamp_ns=msg.stamp_ns,
            people=msg.people,
            groups=confirmed,
            model=self.model,
            latency_ms=(now - msg.stamp_ns) / 1e6,
            frame_id=msg.frame_id,
            pair_ids=tuple(frame.ids) if probs is not None else None,
            pair_probabilities=dense,
            trace=(*msg.trace, stage),
            tentative=tentative,
            pair_sparse=sparse,
        )


def _speeds(msg: People) -> dict[str, float]:
    """Tracked speed (m/s) per person, from the person tracker's velocity (people without a track have none)."""
    return {p.id: math.hypot(p.track.vx, p.track.vy) for p in msg.people if p.track is not None}


def _entry_maker(frame: Frame, probs: np.ndarray | None) -> Callable[[str, tuple[str, ...], int, float], GroupEntry]:
    """Builds a frame's group entries: centre of the members, confidence = mean pair probability among them."""
    index = {pid: i for i, pid in enumerate(frame.ids)}
    positions = frame.positions()

    def make(group_id: str, members: tuple[str, ...], first_seen_ns: int, age_s: float) -> GroupEntry:
        rows = [index[pid] for pid in members]
        confidence = None
        if probs is not None:
            sub = probs[np.ix_(rows, rows)]
            confidence = float(np.clip(sub[~np.eye(len(rows), dtype=bool)].mean(), 0.0, 1.0))
        cx, cy = positions[rows].mean(axis=0)
        return GroupEntry(group_id, members, confidence, (float(cx), float(cy)), first_seen_ns, age_s)

    return make
