"""The orientation service's pure step: ``growl.detections`` + the matching depth frame in,
``growl.people`` out.

Wraps the perception step ``services.orientation.step.orient_and_place`` (biternion CNN on depth
crops, then placement on the floor plane); each person carries the detection it was placed from,
so its box and score are the detector's. No Zenoh here. ``Joiner`` pairs detections with depth
frames by sequence number.

Tracking (``tracking=TrackerParams(...)``, the service's default): one ``RobotTracks`` per robot id (the
payload's ``robot``) follows the placed people over frames; a person's ``id`` is its track id
(``"t17"``: stable while the person stays in view and across short occlusions, never reused by
the process) and carries a ``track`` map (age, hits, velocity). Only tracks confirmed (after
``TrackerParams.min_hits`` measurements) and measured in this frame are published, so a one-frame
false detection never reaches the grouper; the price is that a person appears ``min_hits - 1``
frames after they came into view. When the detections carry the robot's odometry pose, people are
moved into that frame before tracking and the payload's ``frame_id`` is its name (``"odom"``).

``tracking=None`` gives the per-frame people of before (ids ``p0, p1, ...`` in detection order,
no ``track``): the offline chain uses it to score independent scenes, one frame each, so that its
figures stay comparable with the single-frame benchmarks (``services.pipeline.chain``).

A frame the tracker cannot use raises ``StaleFrame`` (a ``ValueError``: the service rejects it,
counts and logs it); resets and other events go to ``report(cause, line)`` (the service counts
and logs them, rate-limited; default: a rate-limited log line here).
"""

from __future__ import annotations

import logging
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from common.camera import CameraModel
from common.messages.camera_frame import CameraFrame
from common.messages.detections import Detections
from common.messages.people import People, PersonEntry, TrackInfo
from common.messages.trace import Stage
from common.runtime.rate_log import RateLimitedLog
from services.orientation.depth_buffer import DepthBuffer
from services.orientation.placement import PlacedPerson
from services.orientation.tracking.appearance import head_height_m
from services.orientation.tracking.measurement import MeasuredPerson, box_at_image_edge
from services.orientation.tracking.odom import Pose2D, PoseJumpLimits
from services.orientation.tracking.params import TrackerParams
from services.orientation.tracking.robot_tracks import ROBOT_FRAME, FrameTracks, RobotTracks

# Robots whose tracks one step keeps; the least recently seen beyond this is forgotten, so that
# payloads naming ever new robots cannot grow the step's memory without bound.
MAX_ROBOTS = 64

_log = RateLimitedLog(logging.getLogger("growl.orientation"), interval_s=5.0)


class StaleFrame(ValueError):
    """A frame whose stamp is not newer than the last one of its robot: skipped, tracks unchanged."""


def _log_event(cause: str, line: str) -> None:
    _log.warning(cause, f"orientation tracking: {cause}: {line}")


@dataclass
class OrientationStep:
    model: Any  # services.orientation.orientation_model.OrientationModel (or anything with .predict)
    mode: str = "metric"
    incarnation: str = ""
    clock: Callable[[], int] = time.time_ns
    camera_pose: dict[str, float] = field(default_factory=dict)  # overrides of height_m / pitch_rad
    tracking: TrackerParams | None = field(default_factory=TrackerParams)  # None: per-frame people, no tracks
    pose_limits: PoseJumpLimits = field(default_factory=PoseJumpLimits)
    report: Callable[[str, str], None] = _log_event  # (cause, line) of each tracking event

    def __post_init__(self) -> None:
        self.model_id = str(getattr(self.model, "model_id", type(self.model).__name__))
        self.sha256 = str(getattr(self.model, "sha256", ""))
        self._robots: OrderedDict[str, RobotTracks] = OrderedDict()

    def tracks_of(self, robot: str) -> RobotTracks:
        """The tracks kept for ``robot`` (created on first use; the least recent beyond ``MAX_ROBOTS`` forgotten)."""
        state = self._robots.get(robot)
        if state is None:
            state = self._robots[robot] = RobotTracks(self.tracking, self.pose_limits)
            while len(self._robots) > MAX_ROBOTS:
                self._robots.popitem(last=False)
        self._robots.move_to_end(robot)
        return state

    def __call__(self, dets: Detections, depth: CameraFrame, received_ns: int) -> People:
        from services.orientation.step import orient_and_place

        if depth.seq != dets.seq:
            raise ValueError(f"depth frame seq {depth.seq} does not match detections seq {dets.seq}")
        state = self.tracks_of(dets.robot) if self.tracking is not None else None
        if state is not None and state.last_stamp_ns is not None and dets.stamp_ns <= state.last_stamp_ns:
            # judged before the network runs: a late or repeated frame costs nothing
            raise StaleFrame(state.update(dets.stamp_ns, ()).events[0].message)
        camera = CameraModel.from_dict({**depth.camera, **self.camera_pose})
        found = list(dets.detections)
        placed = orient_and_place(depth.depth_mm, found, camera, self.model, mode=self.mode) if found else []
        if state is None:
            people, frame_id = _untracked(placed), ROBOT_FRAME
        else:
            odom = dets.odom if dets.odom is not None else depth.odom
            pose = None if odom is None else Pose2D(odom.x, odom.y, odom.yaw)
            edge_px = state.params.edge_box_px
            measured = [
                MeasuredPerson(
                    p.x,
                    p.y,
                    p.theta,
                    at_image_edge=box_at_image_edge(p.detection.box, camera.width, edge_px),
                    height_m=head_height_m(camera, p.x, p.y, p.detection.box, edge_px),
                    colours=p.detection.colours,
                )
                for p in placed
            ]
            tracks = state.update(dets.stamp_ns, measured, pose, ROBOT_FRAME if odom is None else odom.frame_id, camera)
            for event in tracks.events:
                self.report(event.cause, f"robot {dets.robot!r} seq {dets.seq}: {event.message}")
            people, frame_id = _tracked(placed, tracks), tracks.frame_id
        stage = Stage("orientation", self.model_id, self.sha256, self.incarnation, received_ns, self.clock())
        return People(
            robot=dets.robot,
            seq=dets.seq,
            stamp_ns=dets.stamp_ns,
            people=people,
            frame_id=frame_id,
            source="orientation",
            trace=(*dets.trace, stage),
        )


def _depth(p: PlacedPerson) -> float | None:
    return None if p.depth_m is None else float(p.depth_m)


def _untracked(placed: list[PlacedPerson]) -> tuple[PersonEntry, ...]:
    """Per-frame people, ids ``p0, p1, ...`` in detection order (``tracking=None``)."""
    return tuple(
        PersonEntry(id=f"p{i}", x=float(p.x), y=float(p.y), theta=float(p.theta), detection=p.detection, depth_m=_depth(p))
        for i, p in enumerate(placed)
    )


def _tracked(placed: list[PlacedPerson], tracks: FrameTracks) -> tuple[PersonEntry, ...]:
    """The frame's confirmed, measured tracks as people (in detection order): track id, the measured
    position in the tracks' frame, the track's facing, the detection it was measured from; then
    the tracks briefly missed in view (``publish_coasting_s``), at their prediction, no detection."""
    out = []
    for t in tracks.published:
        info = TrackInfo(age_s=t.track.age_s, hits=t.track.hits, vx=t.track.vx, vy=t.track.vy)
        if t.input_index is None:  # missed by the detector this frame: the track's prediction, no detection
            out.append(PersonEntry(t.track.track_id, t.x, t.y, t.theta, None, None, info))
            continue
        p = placed[t.input_index]
        out.append(PersonEntry(t.track.track_id, t.x, t.y, t.theta, p.detection, _depth(p), info))
    return tuple(out)


@dataclass
class JoinResult:
    ready: list[tuple[Detections, int, CameraFrame]]  # (detections, their received_ns, depth frame)
    unmatched: list[str]  # reasons, one per detections payload given up on


class Joiner:
    """Pairs each detections payload with the depth frame of the same ``seq``.

    Depth frames usually arrive first (the detector is one hop further away). Detections whose
    depth frame has not arrived yet wait in one pending slot; a newer detections payload replaces
    them (latest only). Detections whose frame is missing while a newer frame has arrived are given
    up on (frames arrive in order; the camera input drops frames when this service is slow).
    """

    def __init__(self, capacity: int = 8) -> None:
        self.buffer = DepthBuffer(capacity)
        self.pending: tuple[Detections, int] | None = None

    def add_depth(self, frame: CameraFrame, received_ns: int) -> JoinResult:
        self.buffer.add(frame, received_ns)
        return self._flush()

    def add_detections(self, dets: Detections, received_ns: int) -> JoinResult:
        out = JoinResult([], [])
        if self.pending is not None:
            out.unmatched.append(f"detections seq {self.pending[0].seq} replaced by seq {dets.seq} before its depth frame came")
        self.pending = (dets, received_ns)
        flushed = self._flush()
        return JoinResult(flushed.ready, out.unmatched + flushed.unmatched)

    def _flush(self) -> JoinResult:
        out = JoinResult([], [])
        if self.pending is None:
            return out
        dets, received_ns = self.pending
        match = self.buffer.get(dets.seq)
        if match is not None:
            out.ready.append((dets, received_ns, match.frame))
            self.pending = None
            return out
        span = self.buffer.span()
        if span is not None and dets.seq < span[1]:  # frames arrive in order: a newer one came, this one never will
            out.unmatched.append(
                f"no depth frame for detections seq {dets.seq}: buffer holds seq {span[0]}..{span[1]} without it"
            )
            self.pending = None
        return out
