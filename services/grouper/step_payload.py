"""The grouper's pure step: a ``growl.people`` payload in, a ``growl.groups`` payload out.

No Zenoh here: ``services/grouper/service.py`` feeds it and publishes what it returns, and the tests
drive it directly.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from common.messages.groups import GroupEntry, GroupModel, Groups
from common.messages.people import People
from common.messages.trace import Stage
from services.grouper.estimator import GroupEstimator


def describe_estimator(method: str, estimator: GroupEstimator) -> GroupModel:
    """Model identity of a grouping method: GROWL has a model id and weights hash, baselines a
    name-plus-parameters id and an empty hash."""
    return GroupModel(
        method=method, model_id=str(getattr(estimator, "model_id", repr(estimator))), sha256=str(getattr(estimator, "sha256", ""))
    )


@dataclass
class GrouperStep:
    """``step(people, received_ns) -> Groups``; ``incarnation`` identifies this process in traces."""

    method: str
    estimator: GroupEstimator
    incarnation: str = ""
    clock: Callable[[], int] = time.time_ns

    def __post_init__(self) -> None:
        self.model = describe_estimator(self.method, self.estimator)

    def __call__(self, msg: People, received_ns: int) -> Groups:
        frame = msg.to_frame()
        n = len(frame)
        if n >= 2:  # one call: GROWL's groups and probabilities come from one network pass
            members, probs = self.estimator.predict_with_probabilities(frame)
        else:  # nobody or one person: no group is possible, and some methods dislike empty graphs
            members, probs = (), None
        if probs is not None:
            probs = np.asarray(probs, dtype=np.float32)
            if probs.shape != (n, n):
                raise ValueError(f"method {self.method} returned pair probabilities of shape {probs.shape} for {n} people")
        index = {pid: i for i, pid in enumerate(frame.ids)}
        positions = frame.positions()
        entries = []
        for gid, group in enumerate(members):
            rows = [index[pid] for pid in group]
            confidence = None
            if probs is not None and len(rows) >= 2:
                sub = probs[np.ix_(rows, rows)]
                confidence = float(np.clip(sub[~np.eye(len(rows), dtype=bool)].mean(), 0.0, 1.0))
            cx, cy = positions[rows].mean(axis=0)
            entries.append(GroupEntry(gid, tuple(group), confidence, (float(cx), float(cy))))
        now = self.clock()
        stage = Stage("grouper", self.model.model_id, self.model.sha256, self.incarnation, received_ns, now)
        return Groups(
            robot=msg.robot,
            seq=msg.seq,
            stamp_ns=msg.stamp_ns,
            people=msg.people,
            groups=tuple(entries),
            model=self.model,
            latency_ms=(now - msg.stamp_ns) / 1e6,
            frame_id=msg.frame_id,
            pair_ids=tuple(frame.ids) if probs is not None else None,
            pair_probabilities=probs,
            trace=(*msg.trace, stage),
        )
