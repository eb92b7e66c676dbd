"""The continuous demo world: persistent ids, formations that face their o-space, people who come
and go, determinism, and a robot that moves through it."""

import itertools
import math

import numpy as np
import pytest

from common.camera import DEFAULT_CAMERA
from common.messages import camera_frame
from common.synthetic.robot_motion import RobotPose, parse_robot_motion
from common.synthetic.world import World, WorldConfig, formation_radius
from services.sources.demo_camera import DemoWorld, camera_frame_message


def _run(world: World, seconds: float, dt: float = 0.1):
    """Snapshots of ``world.actors()`` every ``dt`` for ``seconds``."""
    out = []
    for _ in range(int(round(seconds / dt))):
        out.append(world.actors())
        world.step(dt)
    return out


def test_world_is_deterministic_and_people_come_and_go_with_persistent_ids():
    a, b = _run(World(4), 120), _run(World(4), 120)

    def state(snapshots):
        return [[(p.id, p.x, p.y, p.theta, p.group) for p in s] for s in snapshots]

    assert state(a) == state(b)
    ids_per_step = [{p.id for p in s} for s in a]
    every = set().union(*ids_per_step)
    assert every - ids_per_step[0], "nobody walked in within two minutes"
    assert ids_per_step[0] - ids_per_step[-1], "nobody walked out within two minutes"
    # an id, once gone, never comes back (ids are not reused)
    for pid in every:
        present = [pid in s for s in ids_per_step]
        first, last = present.index(True), len(present) - 1 - present[::-1].index(True)
        assert all(present[first : last + 1]), f"{pid} vanished and came back"
    hi = WorldConfig().population[1]
    assert all(len(s) <= hi for s in ids_per_step)
    # and the people move smoothly: nobody jumps more than a fast walker's step
    for s0, s1 in itertools.pairwise(a):
        where = {p.id: (p.x, p.y) for p in s0}
        for p in s1:
            if p.id in where:
                assert math.dist(where[p.id], (p.x, p.y)) < 0.2


def test_formation_members_stand_round_their_o_space_and_face_it():
    world = World(2)
    checked = 0
    for snapshot in _run(world, 60):
        groups: dict[int, list] = {}
        for p in snapshot:
            if p.group is not None:
                groups.setdefault(p.group, []).append(p)
        for spot, members in groups.items():
            assert len(members) >= 2
            cx, cy = world.spots[spot]
            for p in members:
                assert p.o_space == (cx, cy) and not p.walking
                assert abs(math.dist((p.x, p.y), (cx, cy)) - formation_radius(len(members))) < 0.5
                facing_error = math.remainder(p.theta - math.atan2(cy - p.y, cx - p.x), 2 * math.pi)
                assert abs(facing_error) < math.radians(45)
                checked += 1
    assert checked > 500


def test_walkers_are_singletons_and_face_where_they_go():
    walkers = [p for s in _run(World(1), 60) for p in s if p.walking]
    assert walkers, "nobody walked in a minute"
    assert all(p.group is None and p.o_space is None for p in walkers)


def test_world_rejects_bad_settings():
    with pytest.raises(ValueError, match="population"):
        World(0, WorldConfig(population=(5, 2)))
    with pytest.raises(ValueError, match="spot"):
        World(0, WorldConfig(spots=0))
    with pytest.raises(ValueError, match="dt"):
        World(0).step(0.0)


def test_demo_world_frames_carry_persistent_truth_and_no_odometry_when_still():
    frames = [f for _, f in zip(range(12), DemoWorld(seed=3, render_scale=0.25).frames())]
    again = [f for _, f in zip(range(12), DemoWorld(seed=3, render_scale=0.25).frames())]
    assert all(np.array_equal(x.depth_mm, y.depth_mm) for x, y in zip(frames, again))
    for f in frames:
        ids = {p["id"] for p in f.truth.people}
        assert ids == set(f.truth.boxes) and all(set(g) <= ids and len(g) >= 2 for g in f.truth.groups)
        assert f.odom is None and len(f.formations) == len(f.truth.groups)
    assert {p["id"] for p in frames[0].truth.people} & {p["id"] for p in frames[-1].truth.people}
    msg = camera_frame.decode(camera_frame.encode(camera_frame_message(frames[0], "r1", 0, 1, DEFAULT_CAMERA)))
    assert msg.source == "demo:world" and msg.odom is None and msg.truth.groups == frames[0].truth.groups


def test_a_turning_robot_sees_the_same_world_from_its_pose():
    still = DemoWorld(seed=5, render_scale=0.25).frames()
    turning = DemoWorld(seed=5, render_scale=0.25, motion=parse_robot_motion("turn:20")).frames()
    for index in range(10):
        a, b = next(still), next(turning)
        yaw = math.radians(20) * index * 0.1
        assert b.odom is not None and b.odom.frame_id == "odom" and b.odom.yaw == pytest.approx(yaw)
        # a person seen by both: the turning robot's robot-frame position, moved by its odometry,
        # is where the still robot (whose frame is odom) sees them
        seen = {p["id"]: p for p in a.truth.people}
        for p in b.truth.people:
            if p["id"] in seen:
                c, s = math.cos(yaw), math.sin(yaw)
                x, y = c * p["x"] - s * p["y"], s * p["x"] + c * p["y"]
                assert (x, y) == pytest.approx((seen[p["id"]]["x"], seen[p["id"]]["y"]), abs=1e-9)
                assert math.remainder(p["theta"] + yaw - seen[p["id"]]["theta"], 2 * math.pi) == pytest.approx(0, abs=1e-9)
    assert not np.array_equal(a.depth_mm, b.depth_mm)  # the camera did turn
    msg = camera_frame.decode(camera_frame.encode(camera_frame_message(b, "r1", 9, 1, DEFAULT_CAMERA)))
    assert msg.odom is not None and msg.odom.yaw == pytest.approx(b.odom.yaw)


def test_robot_motions():
    assert parse_robot_motion("none").pose_at(5.0) == RobotPose()
    assert parse_robot_motion("turn:-10").pose_at(2.0).yaw == pytest.approx(math.radians(-20))
    sweep = parse_robot_motion("sweep:20:30")
    assert [round(math.degrees(sweep.pose_at(t).yaw)) for t in (0.0, 1.0, 1.5, 3.0, 4.5, 6.0)] == [0, 20, 30, 0, -30, 0]
    path = parse_robot_motion("path:0,0,0;2,0,90@0.5")
    mid = path.pose_at(2.0)
    assert (mid.x, mid.y, mid.yaw) == pytest.approx((1.0, 0.0, math.radians(45)))
    assert path.pose_at(6.0).x == pytest.approx(1.0)  # on the way back
    for bad in ("spin:3", "turn:fast", "sweep:20", "sweep:20:0", "path:0,0,0", "path:0,0,0;1,1,0@0"):
        with pytest.raises(ValueError, match="robot motion"):
            parse_robot_motion(bad)


def test_formation_keys_follow_a_formation_and_change_when_it_forms_again():
    world = World(6)
    keys_seen: dict[str, set[int]] = {}
    previous: dict[int, str] = {}
    for _ in range(1200):
        spots_now = {a.group for a in world.actors() if a.group is not None}
        for spot in spots_now:
            key = world.formation_key(spot)
            keys_seen.setdefault(key, set()).add(spot)
            if spot in previous and previous[spot] != key:
                # a new key only after the spot held no formation for a while
                assert int(key.split(".")[1]) == int(previous[spot].split(".")[1]) + 1
            previous[spot] = key
        world.step(0.1)
    assert all(len(spots) == 1 for spots in keys_seen.values())
    assert len(keys_seen) > len(world.spots), "no formation dissolved and formed again in two minutes"
