"""One robot's person tracks as the orientation service keeps them between frames.

``PersonTracker`` knows tracks; the service must also remember, per robot, what the next frame is
judged against: the last stamp, the coordinate frame the tracks live in (``robot``, or the odometry
frame a camera frame's pose names) and the last robot pose. ``RobotTracks.update`` takes one frame's
placed people in the robot frame, moves them into the odometry frame when the frame carries a pose,
and advances the tracker. What the service publishes is ``FrameTracks.published``: the tracks that
are confirmed **and** measured in this frame, and those missed for at most
``TrackerParams.publish_coasting_s`` inside the camera's field of view (a detector miss, or a
brief occlusion: published at the prediction, without a detection). A tentative track never reaches the grouper (that is what
removes one-frame false detections); a track out of view or hidden behind someone nearer is kept
(up to ``unseen_max_age_s``) but not published.

Every unusual frame comes back as one ``TrackingEvent`` per cause, with a line that names it, so
the service logs and counts it and keeps going:

============== =================================================================================
cause          when, and what happens
============== =================================================================================
stale frame    stamp not newer than the last accepted one: the frame is skipped, tracks unchanged
time jump      stamp more than ``max_time_jump_s`` after the last: every track ends, fresh start
frame change   the coordinate frame differs from the last frame's (a pose appeared, vanished or
               names another frame): every track ends (old positions mean nothing in the new one)
pose jump      the robot moved or turned faster than ``PoseJumpLimits`` allow since the last
               frame (an odometry reset or relocalisation): every track ends
empty frame    nobody measured while tracks exist: they coast (nothing is published)
bad measurement a placed person with a non-finite or absurd position (dropped), or a non-finite
               facing (position used, facing kept from the track)
============== =================================================================================
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from common.camera import CameraModel
from common.frame_clock import NS_PER_S
from services.orientation.tracking.measurement import MeasuredPerson
from services.orientation.tracking.odom import Pose2D, PoseJumpLimits, people_to_odom, pose_jump_reason
from services.orientation.tracking.params import TrackerParams
from services.orientation.tracking.person_tracker import PersonTracker
from services.orientation.tracking.result import TrackedPerson
from services.orientation.tracking.visibility import TrackView

ROBOT_FRAME = "robot"
CAUSES = ("stale frame", "time jump", "frame change", "pose jump", "empty frame", "bad measurement")


@dataclass(frozen=True)
class TrackingEvent:
    """Something unusual in one frame: ``cause`` (one of ``CAUSES``) and a line naming it."""

    cause: str
    message: str


@dataclass(frozen=True)
class PublishedTrack:
    """A confirmed track measured in this frame: the index of its measurement in the frame's input
    list, the measured position (m, in the tracks' frame), the track's facing (smoothed if the
    parameters say so) and the track itself (id, age, hits, velocity). Or one missed where the
    camera could see it, within ``publish_coasting_s``: ``input_index`` None and its predicted
    position."""

    input_index: int | None
    x: float
    y: float
    theta: float
    track: TrackedPerson


@dataclass(frozen=True)
class FrameTracks:
    """What one frame gave: the frame the coordinates are in, the tracks to publish, the events."""

    frame_id: str
    published: tuple[PublishedTrack, ...]
    events: tuple[TrackingEvent, ...]
    skipped: bool = False


class RobotTracks:
    """The tracker of one robot and the last stamp, frame and pose it judges the next frame by."""

    def __init__(self, params: TrackerParams | None = None, limits: PoseJumpLimits | None = None) -> None:
        self.params = params or TrackerParams()
        self.limits = limits or PoseJumpLimits()
        self.tracker = PersonTracker(self.params)
        self.last_stamp_ns: int | None = None
        self.frame_id: str | None = None
        self.pose: Pose2D | None = None

    def update(
        self,
        stamp_ns: int,
        people: Sequence[MeasuredPerson],
        pose: Pose2D | None = None,
        frame_id: str = ROBOT_FRAME,
        camera: CameraModel | None = None,
    ) -> FrameTracks:
        """Track one frame's people (robot frame); ``pose`` is the robot's pose in ``frame_id``, or None.

        ``camera`` (the frame's camera model) tells the tracker where the camera could see: a track
        out of its view or behind a nearer person is not ended by the miss (``TrackView``).
        """
        frame_id = frame_id if pose is not None else ROBOT_FRAME
        last = self.last_stamp_ns
        if last is not None and stamp_ns <= last:
            what = "repeats" if stamp_ns == last else f"is {(last - stamp_ns) / NS_PER_S:.3f} s older than"
            line = f"frame stamp {stamp_ns} {what} the last frame's ({last}): frame skipped, tracks unchanged"
            return FrameTracks(self.frame_id or frame_id, (), (TrackingEvent("stale frame", line),), skipped=True)

        events: list[TrackingEvent] = []
        time_jump = last is not None and (stamp_ns - last) / NS_PER_S > self.params.max_time_jump_s
        if not time_jump and self.frame_id is not None and frame_id != self.frame_id:
            change = f"coordinate frame changed from {self.frame_id!r} to {frame_id!r} at {stamp_ns}"
            self.tracker.reset(change)
            events.append(TrackingEvent("frame change", f"{change}: tracks reset"))
        elif not time_jump and pose is not None and self.pose is not None and last is not None:
            reason = pose_jump_reason(self.pose, last, pose, stamp_ns, self.limits)
            if reason is not None:
                self.tracker.reset(reason)
                events.append(TrackingEvent("pose jump", f"{reason}: tracks reset"))
        had_tracks = bool(self.tracker.tracks)
        self.last_stamp_ns, self.frame_id, self.pose = stamp_ns, frame_id, pose

        placed = people_to_odom(pose, people) if pose is not None else list(people)
        view = None
        if camera is not None:
            at = pose if pose is not None and pose.is_finite() else Pose2D(0.0, 0.0, 0.0)
            view = TrackView.from_camera(camera, at.x, at.y, at.yaw)
        result = self.tracker.update(stamp_ns, placed, view)
        reasons = list(result.reasons)
        if time_jump and reasons:
            events.append(TrackingEvent("time jump", reasons.pop(0)))
        coast = [r for r in reasons if "no measured people" in r]
        bad = [r for r in reasons if r not in coast]
        if bad:
            more = f" (and {len(bad) - 1} more in this frame)" if len(bad) > 1 else ""
            events.append(TrackingEvent("bad measurement", bad[0] + more))
        elif coast and had_tracks and not people:
            events.append(TrackingEvent("empty frame", coast[0]))

        published = []
        hold_s = self.params.publish_coasting_s
        for t in result.tracks:
            i = t.measurement_index
            if not t.confirmed or t.theta is None:
                continue
            if i is not None:
                published.append(PublishedTrack(i, placed[i].x, placed[i].y, t.theta, t))
            elif t.in_view and t.time_since_update_s <= hold_s + 1e-9:
                published.append(PublishedTrack(None, t.x, t.y, t.theta, t))  # a detector miss: the prediction
        published.sort(key=lambda p: (p.input_index is None, p.input_index or 0))
        return FrameTracks(frame_id, tuple(published), tuple(events))
