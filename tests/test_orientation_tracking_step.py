"""The orientation step with person tracking: sequences of rendered frames through ``OrientationStep``.

Ids stay with a walking person, survive a two-frame miss, are new after a track expired (and never
reused), survive a turning robot when frames carry its odometry pose, and every kind of bad input
(a frame older than the last, a time jump, a pose jump, an empty frame, a NaN position) gives one
event naming its cause while the step goes on.
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest

from common.camera import DEFAULT_CAMERA
from common.detection import Detection
from common.messages import camera_frame, detections, people
from common.messages.camera_frame import CameraFrame, OdomPose
from common.messages.detections import Detections
from common.synthetic import render
from common.synthetic.layout import SceneActor
from services.orientation.step_payload import OrientationStep, StaleFrame
from services.orientation.tracking import MeasuredPerson, TrackerParams
from services.orientation.tracking.robot_tracks import RobotTracks

DT_NS = 100_000_000  # 10 fps
T0 = 1_700_000_000_000_000_000  # in the past: a stamp ahead of the clock is refused by the decoders


class FacingCamera:
    """Test double for the orientation network: everyone faces the camera (ray-relative 0)."""

    model_id = "facing-camera"
    sha256 = ""

    def predict(self, depth_mm, boxes):
        return np.zeros(len(boxes))


class Events:
    """Collects the step's tracking events."""

    def __init__(self) -> None:
        self.got: list[tuple[str, str]] = []

    def __call__(self, cause: str, line: str) -> None:
        self.got.append((cause, line))

    def causes(self) -> list[str]:
        return [c for c, _ in self.got]


def world_to_robot(pose: OdomPose | None, x: float, y: float, theta: float) -> tuple[float, float, float]:
    if pose is None:
        return x, y, theta
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    dx, dy = x - pose.x, y - pose.y
    return c * dx + s * dy, -s * dx + c * dy, theta - pose.yaw


def frame_of(
    actors: dict[str, tuple[float, float, float]], k: int, pose: OdomPose | None = None, hide: tuple[str, ...] = ()
) -> tuple[Detections, CameraFrame, dict[str, tuple[float, float, float, float]]]:
    """Frame ``k`` (stamp T0 + k * 0.1 s) of people at world poses ``actors``; ``hide`` leaves some undetected."""
    shown = [SceneActor(pid, *world_to_robot(pose, *xyt)) for pid, xyt in actors.items()]
    sf = render(shown, DEFAULT_CAMERA, np.random.default_rng(k), noise=False)
    stamp = T0 + k * DT_NS
    cam = camera_frame.decode(
        camera_frame.encode(CameraFrame("r1", k, stamp, DEFAULT_CAMERA.to_dict(), sf.depth_mm, None, "test", None, pose))
    )
    found = tuple(Detection(b, 1.0) for pid, b in sorted(sf.boxes.items()) if pid not in hide)
    dets = detections.decode(detections.encode(Detections("r1", k, stamp, DEFAULT_CAMERA.to_dict(), found, (), pose)))
    return dets, cam, dict(sf.boxes)


def ids_by_actor(out: people.People, boxes: dict) -> dict[str, str]:
    """Published track id of each detected actor (matched by its detection box; a track published
    through a detector miss has none)."""
    by_box = {tuple(b): pid for pid, b in boxes.items()}
    return {by_box[tuple(p.box)]: p.id for p in out.people if p.box is not None}


def coasting_ids(out: people.People) -> list[str]:
    """Ids published without a detection: tracks missed in view within publish_coasting_s."""
    return [p.id for p in out.people if p.detection is None]


def run(step: OrientationStep, dets: Detections, cam: CameraFrame) -> people.People:
    out = step(dets, cam, received_ns=0)
    return people.decode(people.encode(out))  # what the grouper would read


def walkers(k: int) -> dict[str, tuple[float, float, float]]:
    """One person walking across at 0.8 m/s, one standing."""
    return {"walker": (3.5, 1.2 - 0.08 * k, -math.pi / 2), "stander": (2.5, -1.0, 0.5)}


def test_ids_stay_with_a_walking_person_and_tracks_carry_age_hits_velocity():
    step = OrientationStep(FacingCamera(), report=Events())
    seen = []
    for k in range(8):
        dets, cam, boxes = frame_of(walkers(k), k)
        out = run(step, dets, cam)
        seen.append(ids_by_actor(out, boxes))
        assert out.frame_id == "robot"
    assert seen[0] == {} and seen[1] == {}  # tentative until min_hits = 3 measurements
    assert set(seen[2]) == {"walker", "stander"}
    assert all(s == seen[2] for s in seen[2:]), seen
    assert len(set(seen[2].values())) == 2 and all(i.startswith("t") for i in seen[2].values())
    last = {p.id: p for p in out.people}
    walker = last[seen[-1]["walker"]].track
    assert walker is not None and walker.hits == 8 and walker.age_s == pytest.approx(0.7)
    assert walker.vy == pytest.approx(-0.8, abs=0.25) and abs(walker.vx) < 0.25
    stander = last[seen[-1]["stander"]].track
    assert stander is not None and math.hypot(stander.vx, stander.vy) < 0.25


def _walker_missed_then_away(params: TrackerParams) -> tuple[list[dict[str, str]], list[dict[str, str]]]:
    """The walker is missed for two frames (5, 6), then for 1.7 s (frames 10-26) while standing
    where they were at frame 9, and detected again (27-29). Returns the ids per actor of frames
    0-26 and of frames 27-29."""
    step = OrientationStep(FacingCamera(), report=Events(), tracking=params)
    ids, outs = [], []
    for k in range(10):
        dets, cam, boxes = frame_of(walkers(k), k, hide=("walker",) if k in (5, 6) else ())
        outs.append(run(step, dets, cam))
        ids.append(ids_by_actor(outs[-1], boxes))
    assert "walker" not in ids[5] and "walker" not in ids[6]  # not detected ...
    # ... but published through the miss (publish_coasting_s = 0.5 s), at the track's prediction
    assert coasting_ids(outs[5]) == coasting_ids(outs[6]) == [ids[4]["walker"]]
    walker6 = next(p for p in outs[6].people if p.detection is None)
    x6, y6, _ = walkers(6)["walker"]
    assert math.hypot(walker6.x - x6, walker6.y - y6) < 0.2 and walker6.depth_m is None
    assert ids[7]["walker"] == ids[4]["walker"] and ids[9]["walker"] == ids[4]["walker"]
    first = ids[4]["walker"]
    for k in range(10, 27):
        dets, cam, boxes = frame_of(walkers(9), k, hide=("walker",))
        out = run(step, dets, cam)
        ids.append(ids_by_actor(out, boxes))
        assert coasting_ids(out) == ([first] if k <= 14 else [])  # published 0.5 s after the last hit (k = 9)
    assert ids[-1]["stander"] == ids[4]["stander"]
    back = []
    for k in range(27, 30):
        dets, cam, boxes = frame_of(walkers(9), k)
        back.append(ids_by_actor(run(step, dets, cam), boxes))
    return ids, back


def test_a_two_frame_miss_keeps_the_id_and_a_track_gone_for_long_comes_back_with_a_new_one():
    # re-identification off: the walker's track is unmeasured for 1.7 s; back, a new id
    ids, back = _walker_missed_then_away(TrackerParams(reid_max_distance_m=0.0))
    first = ids[4]["walker"]
    assert "walker" not in back[0] and back[2]["walker"] != first
    assert back[2]["walker"] not in {i for d in ids for i in d.values()}, "an id was reused"
    # with it (the default): the lost track is still there, the person is back within
    # reid_max_distance_m of its prediction with the same height, and takes the old id back
    ids, back = _walker_missed_then_away(TrackerParams())
    assert "walker" not in back[0] and back[2]["walker"] == ids[4]["walker"]


def test_a_turning_robot_with_odometry_keeps_ids_and_publishes_in_odom():
    """The robot turns at 20 deg/s on the spot; two people stand still in the room."""
    room = {"a": (3.0, 0.6, math.pi), "b": (3.2, -0.8, 2.5)}
    step = OrientationStep(FacingCamera(), report=Events())
    yaw_rate = math.radians(20.0)
    outs, ids = [], []
    for k in range(12):
        pose = OdomPose(1.0, 0.5, yaw_rate * 0.1 * k - 0.1, "odom")
        # the people in odom; frame_of renders them where the turned robot sees them
        dets, cam, boxes = frame_of({p: (x + 1.0, y + 0.5, t) for p, (x, y, t) in room.items()}, k, pose)
        out = run(step, dets, cam)
        outs.append(out)
        ids.append(ids_by_actor(out, boxes))
    assert all(o.frame_id == "odom" for o in outs)
    assert all(d == ids[2] for d in ids[2:]) and set(ids[2]) == {"a", "b"}
    for out, found in zip(outs[2:], ids[2:]):
        for actor, pid in found.items():
            p = next(q for q in out.people if q.id == pid)
            x, y, _ = room[actor]
            assert math.hypot(p.x - (x + 1.0), p.y - (y + 0.5)) < 0.35, (actor, p)  # still in odom
            assert p.track is not None and math.hypot(p.track.vx, p.track.vy) < 0.3


def test_without_tracking_people_are_per_frame_as_before():
    dets, cam, _ = frame_of(walkers(0), 0)
    out = OrientationStep(FacingCamera(), tracking=None)(dets, cam, 0)
    assert [p.id for p in out.people] == ["p0", "p1"] and all(p.track is None for p in out.people)
    out = OrientationStep(FacingCamera(), tracking=TrackerParams(min_hits=1))(dets, cam, 0)
    assert len(out.people) == 2 and all(p.track is not None and p.track.hits == 1 for p in out.people)


def test_a_frame_older_than_the_last_is_refused_and_the_tracks_go_on():
    events = Events()
    step = OrientationStep(FacingCamera(), report=events)
    for k in range(4):
        dets, cam, boxes = frame_of(walkers(k), k)
        before = ids_by_actor(run(step, dets, cam), boxes)
    old, old_cam, _ = frame_of(walkers(2), 2)
    with pytest.raises(StaleFrame, match=r"0\.100 s older than the last frame's"):
        step(old, old_cam, 0)
    with pytest.raises(StaleFrame, match="repeats"):
        step(dets, cam, 0)
    dets, cam, boxes = frame_of(walkers(4), 4)
    assert ids_by_actor(run(step, dets, cam), boxes) == before
    assert events.got == []  # refused frames are the service's to count (it rejects the ValueError)


def test_a_time_jump_resets_the_tracks_with_one_event():
    events = Events()
    step = OrientationStep(FacingCamera(), report=events)
    for k in range(3):
        dets, cam, boxes = frame_of(walkers(k), k)
        before = ids_by_actor(run(step, dets, cam), boxes)
    dets, cam, boxes = frame_of(walkers(3), 3 + 30)  # 3.1 s later: more than max_time_jump_s
    assert ids_by_actor(run(step, dets, cam), boxes) == {}  # new tentative tracks
    assert events.causes() == ["time jump"] and "3.100 s after the last frame" in events.got[0][1]
    for k in (34, 35):
        dets, cam, boxes = frame_of(walkers(3), k)
        after = ids_by_actor(run(step, dets, cam), boxes)
    assert set(after) == set(before) and not set(after.values()) & set(before.values())


def test_a_pose_jump_and_a_change_of_frame_reset_the_tracks():
    events = Events()
    step = OrientationStep(FacingCamera(), report=events)
    room = {"a": (3.0, 0.5, math.pi)}
    for k in range(3):
        dets, cam, boxes = frame_of(room, k, OdomPose(0.0, 0.0, 0.0))
        first = ids_by_actor(run(step, dets, cam), boxes)
    moved = OdomPose(0.0, 0.0, 0.6)  # 34 deg in 0.1 s: no robot turns like that
    shifted = {"a": (3.0 * math.cos(0.6) - 0.5 * math.sin(0.6), 3.0 * math.sin(0.6) + 0.5 * math.cos(0.6), math.pi)}
    dets, cam, boxes = frame_of(shifted, 3, moved)
    assert ids_by_actor(run(step, dets, cam), boxes) == {}
    assert events.causes() == ["pose jump"] and "turned 34.4 deg in 0.100 s" in events.got[0][1]
    dets, cam, boxes = frame_of(room, 4)  # the pose is gone: back to the robot frame
    out = run(step, dets, cam)
    assert out.frame_id == "robot" and events.causes() == ["pose jump", "frame change"]
    assert "'odom' to 'robot'" in events.got[1][1] and first


def test_an_empty_frame_lets_tracks_coast_with_one_event():
    events = Events()
    step = OrientationStep(FacingCamera(), report=events)
    for k in range(3):
        dets, cam, boxes = frame_of(walkers(k), k)
        before = ids_by_actor(run(step, dets, cam), boxes)
    dets, cam, _ = frame_of(walkers(3), 3, hide=("walker", "stander"))
    out = run(step, dets, cam)  # nobody detected: both published through the miss, without detections
    assert sorted(coasting_ids(out)) == sorted(before.values()) and len(out.people) == 2
    assert events.causes() == ["empty frame"] and "2 track(s) coast" in events.got[0][1]
    dets, cam, boxes = frame_of(walkers(4), 4)
    assert ids_by_actor(run(step, dets, cam), boxes) == before


def test_nan_positions_are_dropped_with_one_event_and_the_others_tracked():
    tracks = RobotTracks(TrackerParams(min_hits=2))
    good = MeasuredPerson(2.0, 0.0, 0.0)
    for k in range(2):
        tracks.update(T0 + k * DT_NS, [good, MeasuredPerson(3.0, 1.0, 0.0)])
    out = tracks.update(T0 + 2 * DT_NS, [good, MeasuredPerson(float("nan"), 1.0, 0.0), MeasuredPerson(4.0, float("inf"), 0.0)])
    assert [e.cause for e in out.events] == ["bad measurement"]
    assert "position (nan, 1.0) is not finite" in out.events[0].message and "1 more" in out.events[0].message
    # the good one measured; the one at (3, 1), whose measurement was dropped, through the miss
    assert [p.input_index for p in out.published] == [0, None]
    assert out.published[1].x == pytest.approx(3.0, abs=0.05) and out.published[1].y == pytest.approx(1.0, abs=0.05)
    out = tracks.update(T0 + 3 * DT_NS, [MeasuredPerson(2.0, 0.0, float("nan"))])  # facing lost: the track's kept
    assert [e.cause for e in out.events] == ["bad measurement"] and [p.input_index for p in out.published] == [0, None]
    assert out.published[0].theta == pytest.approx(0.0) and out.published[0].x == 2.0


def test_robots_are_tracked_apart():
    step = OrientationStep(FacingCamera(), report=Events())
    for k in range(3):
        dets, cam, _ = frame_of(walkers(k), k)
        step(dets, cam, 0)
    other = Detections("r2", 0, T0, dets.camera, dets.detections)  # an older stamp, but another robot
    out = step(other, CameraFrame("r2", 0, T0, cam.camera, cam.depth_mm), 0)
    assert out.people == ()  # r2's first frame: tentative tracks only
    assert len(step.tracks_of("r1").tracker.tracks) == 2 and len(step.tracks_of("r2").tracker.tracks) == 2


def test_the_default_report_logs_one_line_per_cause_and_interval(caplog):
    step = OrientationStep(FacingCamera())
    dets, cam, _ = frame_of(walkers(0), 0)
    step(dets, cam, 0)
    with caplog.at_level(logging.WARNING, logger="growl.orientation"):
        for k in (40, 80, 120):  # three time jumps within the rate-limit interval
            dets, cam, _ = frame_of(walkers(0), k)
            step(dets, cam, 0)
    lines = [r.getMessage() for r in caplog.records if "time jump" in r.getMessage()]
    assert len(lines) == 1 and "max_time_jump_s" in lines[0]


def test_serve_flags_and_env_overrides_make_the_tracker_params(monkeypatch, capsys):
    import argparse

    from common.cli import UserError
    from services.orientation.cli.serve import add_arguments, tracking_from_args

    def parse(*argv: str):
        parser = argparse.ArgumentParser()
        add_arguments(parser)
        return tracking_from_args(parser.parse_args(list(argv)))

    assert parse() == TrackerParams()
    assert parse("--tracking", "off") is None
    got = parse("--min-hits", "2", "--max-age-s", "3", "--facing-time-constant-s", "0", "--fuse-heading", "on")
    assert (got.min_hits, got.max_age_s, got.orientation_time_constant_s, got.fuse_heading) == (2, 3.0, 0.0, True)
    assert parse("--publish-coasting-s", "0").publish_coasting_s == 0.0
    assert parse("--gallery-keep-s", "0").gallery_keep_s == 0.0 and parse().gallery_keep_s == TrackerParams().gallery_keep_s
    with pytest.raises(UserError, match="gallery_keep_s: must be >= 0"):
        parse("--gallery-keep-s", "-1")
    monkeypatch.setenv("GROWL_TRACK_GALLERY_KEEP_S", "20")
    assert parse().gallery_keep_s == 20.0
    monkeypatch.setenv("GROWL_TRACK_MIN_HITS", "1")
    monkeypatch.setenv("GROWL_TRACK_PUBLISH_COASTING_S", "0.2")
    monkeypatch.setenv("GROWL_TRACKING", "on")
    assert parse().min_hits == 1 and parse().publish_coasting_s == 0.2
    with pytest.raises(UserError, match="publish_coasting_s: must be a finite number"):
        parse("--publish-coasting-s", "nan")
    with pytest.raises(UserError, match="min_hits: must be an integer >= 1"):
        parse("--min-hits", "0")
    off = parse("--track-colours", "off")
    assert off == parse().without_colours() and not off.uses_colours and parse().uses_colours
    monkeypatch.setenv("GROWL_TRACK_COLOURS", "maybe")
    with pytest.raises(UserError, match="GROWL_TRACK_COLOURS must be 'on' or 'off', got 'maybe'"):
        parse()
    monkeypatch.setenv("GROWL_TRACK_COLOURS", "on")
    monkeypatch.setenv("GROWL_TRACK_MAX_AGE_S", "soon")  # a bad env value: argparse names the flag
    with pytest.raises(SystemExit):
        parse()
    assert "argument --max-age-s: invalid float value: 'soon'" in capsys.readouterr().err


def test_a_robot_that_looks_away_for_longer_than_max_age_gets_the_same_ids_back():
    """The robot turns 120 deg away and back at 60 deg/s, 4 s away from two standing people (max_age_s is
    1.5 s): out of the camera's view their tracks are kept in odom, not published, and paired again."""
    room = {"a": (3.0, 0.5, math.pi), "b": (3.4, -0.7, 2.5)}
    step = OrientationStep(FacingCamera(), report=Events())
    rate = math.radians(60.0) * 0.1

    def yaw(k: int) -> float:
        return min(k * rate, math.radians(120)) if k < 30 else max(math.radians(120) - (k - 30) * rate, 0.0)

    ids, published = [], []
    for k in list(range(3)) + list(range(3, 55)):
        pose = OdomPose(0.0, 0.0, yaw(max(k - 3, 0)), "odom")
        dets, cam, boxes = frame_of(room, k, pose)
        out = run(step, dets, cam)
        ids.append(ids_by_actor(out, boxes))
        published.append(len(out.people))
    assert set(ids[2]) == {"a", "b"}
    away = [i for i, d in enumerate(ids) if not d]
    assert len(away) >= 30 and all(published[i] == 0 for i in away)  # > 3 s unseen, nobody published
    assert ids[-1] == ids[2]


def test_the_detections_colour_signatures_reach_the_tracker(monkeypatch):
    seen: list[list[MeasuredPerson]] = []
    original = RobotTracks.update

    def spy(self, stamp_ns, measured, *args, **kwargs):
        seen.append(list(measured))
        return original(self, stamp_ns, measured, *args, **kwargs)

    monkeypatch.setattr(RobotTracks, "update", spy)
    dets, cam, _ = frame_of({"a": (3.0, 0.0, math.pi), "b": (3.5, -1.2, math.pi)}, 0)
    colours = (0.5, 0.25, 0.125, math.nan, math.nan, math.nan)
    dets = Detections(
        dets.robot,
        dets.seq,
        dets.stamp_ns,
        dets.camera,
        (Detection(dets.detections[0].box, 1.0, None, colours), dets.detections[1]),
    )
    OrientationStep(FacingCamera(), report=Events())(dets, cam, 0)
    (measured,) = seen
    by_colours = sorted((m.colours is None, m.colours[:3] if m.colours else None) for m in measured)
    assert by_colours == [(False, colours[:3]), (True, None)]
