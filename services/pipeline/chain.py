"""The offline chain: the three services' payload steps, in one process, on one camera frame.

``camera frame -> DetectorStep -> growl.detections -> Joiner (with the same frame's depth) ->
OrientationStep -> growl.people -> GrouperStep -> growl.groups``: the same step objects the
services run between Zenoh subscriptions, fed directly. Benchmarks, ``python -m services.pipeline
evaluate`` and the integration test (which checks that the running services over Zenoh give exactly
what this chain gives) all use this one chain, so there is one definition of what the system
computes from a frame.

Tracking: the orientation service tracks people over frames (``OrientationStep(tracking=...)``)
and the grouper service tracks groups (``GrouperStep(tracking=...)``). The chain does neither by
default (``build_chain(tracking=None, group_tracking=None)``): its benchmarks and ``evaluate``
score independent scenes, one frame each, where no track could ever be confirmed, so the chain
gives per-frame people (ids ``p0, p1, ...``) and per-frame groups, and its figures stay comparable
with the single-frame ones before tracking. Pass the services' parameters to compute what the
services compute over a stream of frames (the integration test does).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from common.messages.camera_frame import CameraFrame
from common.messages.groups import Groups
from common.messages.people import People
from services.detector.backends.base import DetectorBackend
from services.detector.step_payload import DetectorStep
from services.grouper.estimator import GroupEstimator
from services.grouper.group_tracking import GroupTrackerParams
from services.grouper.step_payload import GrouperStep
from services.orientation.step_payload import Joiner, OrientationStep
from services.orientation.tracking.params import TrackerParams


@dataclass
class OfflineChain:
    """``chain(frame) -> Groups``, or ``chain.perceive(frame) -> People`` for the first two steps.

    ``group`` may be ``None`` for perception only (e.g. while a grouping method is still to be
    fitted on what the perception gives); ``__call__`` then refuses. ``clock`` stamps the
    ``received_ns`` each step records in the payload's trace.
    """

    detect: DetectorStep
    orient: OrientationStep
    group: GrouperStep | None = None
    clock: Callable[[], int] = time.time_ns
    joiner: Joiner = field(default_factory=Joiner)

    def perceive(self, frame: CameraFrame) -> People:
        """Detector and orientation steps: the ``growl.people`` payload of ``frame``.

        The detections are joined with their depth frame by the orientation service's ``Joiner``,
        as in the running system; offline both arrive together, so a join failure is a bug and
        raises ``RuntimeError``.
        """
        detections = self.detect(frame, self.clock())
        self.joiner.add_depth(frame, self.clock())
        joined = self.joiner.add_detections(detections, self.clock())
        if joined.unmatched or len(joined.ready) != 1:
            raise RuntimeError(f"offline join of frame seq {frame.seq} failed: {joined.unmatched or 'no depth frame'}")
        dets, received_ns, depth = joined.ready[0]
        return self.orient(dets, depth, received_ns)

    def group_people(self, people: People) -> Groups:
        """The grouper step on a people payload (the chain's own, or one edited by a benchmark)."""
        if self.group is None:
            raise RuntimeError("this chain has no grouper step (built for perception only)")
        return self.group(people, self.clock())

    def __call__(self, frame: CameraFrame) -> Groups:
        return self.group_people(self.perceive(frame))


def build_chain(
    backend: DetectorBackend,
    orientation: Any,
    method: str | None = None,
    grouping: GroupEstimator | None = None,
    mode: str = "metric",
    camera_pose: dict[str, float] | None = None,
    tracking: TrackerParams | None = None,
    group_tracking: GroupTrackerParams | None = None,
) -> OfflineChain:
    """A chain from its three parts: a detector backend (``services.detector.backends``), an
    orientation model (``OrientationModel`` or anything with ``predict(depth_mm, boxes)``)
    and, optionally, a grouping method with its name (``services.grouper.methods``). ``tracking``:
    the person tracker's parameters, or None for per-frame people; ``group_tracking``: the group
    tracker's, or None for per-frame groups (see the module docstring)."""
    if (method is None) != (grouping is None):
        raise ValueError("give both the grouping method's name and the method, or neither")
    pose = dict(camera_pose or {})
    group = None
    if method is not None and grouping is not None:
        group = GrouperStep(method, grouping, tracking=group_tracking)
    orient = OrientationStep(orientation, mode=mode, camera_pose=pose, tracking=tracking)
    return OfflineChain(DetectorStep(backend, camera_pose=pose), orient, group)
