"""The ROS 2 output adapter without Zenoh: every message of a groups payload, decoded back from its
CDR bytes with rosbags into the type its encoding names, with the capture stamp and the mapped frame;
the marker array's ids, colours and labels; bad payloads refused naming the key; the command line."""

from __future__ import annotations

import argparse
import math
import zlib
from typing import Any

import numpy as np
import pytest

from common.group_colours import GREY, group_colour
from common.messages import MessageError, groups, people
from common.messages.groups import GroupEntry, GroupModel, Groups
from common.messages.people import PersonEntry, TrackInfo
from common.ros import group_markers as markers
from common.ros.group_messages import TOPIC_TYPES, ros_samples
from common.ros.types import deserialize, stamp_ns_of, typename_of_encoding
from services.ros_bridge.cli.serve import add_arguments, parse_frame_names, selection_from_args
from services.ros_bridge.step import RosBridgeStep, check_prefix

STAMP = 1_766_000_123_456_789_012
MODEL = GroupModel("growl", "model-1", "ab" * 32)


def person(pid: str, x: float, y: float, theta: float, track: TrackInfo | None = None) -> PersonEntry:
    return PersonEntry(pid, x, y, theta, track=track)


def sample_groups(robot: str = "r1", seq: int = 41, stamp_ns: int = STAMP, frame_id: str = "robot") -> Groups:
    crowd = (
        person("t1", 2.0, 0.5, -2.6, TrackInfo(3.25, 30, 0.1, -0.2)),
        person("t2", 2.0, -0.5, 2.6, TrackInfo(1.5, 12, 0.0, 0.3)),
        person("t3", 4.0, 1.0, 0.3),
        person("t4", 4.8, 1.2, 3.0, TrackInfo(0.4, 4, 0.0, 0.0)),
        person("t5", 6.0, -2.0, 1.0, TrackInfo(0.2, 2, 0.5, 0.5)),
        person("t6", 6.6, -2.1, -2.0, TrackInfo(0.2, 2, 0.0, 0.0)),
        person("t7", 1.0, 3.0, 0.0),  # alone
    )
    return Groups(
        robot=robot,
        seq=seq,
        stamp_ns=stamp_ns,
        people=crowd,
        groups=(
            GroupEntry("g3", ("t1", "t2"), 0.8, (2.0, 0.0), STAMP - 4_000_000_000, 4.0),
            GroupEntry("g9", ("t3", "t4"), None, (4.4, 1.1), STAMP - 1_250_000_000, 1.25),
        ),
        tentative=(GroupEntry("g11", ("t5", "t6"), 0.4, (6.3, -2.05), STAMP - 200_000_000, 0.2),),
        model=MODEL,
        latency_ms=12.0,
        frame_id=frame_id,
    )


def decoded(outputs: list[Any]) -> list[tuple[str, str, Any]]:
    """``(key, type, message)`` of each CDR output, decoded with rosbags into the type its encoding names."""
    out = []
    for item in outputs:
        typename = typename_of_encoding(item.encoding)
        assert typename is not None, f"{item.key}: encoding {item.encoding!r} names no ROS type"
        assert item.encoding == f"application/cdr;{typename}"
        out.append((item.key, typename, deserialize(item.data, typename, item.key)))
    return out


def yaw_of(q: Any) -> float:
    assert q.x == 0.0 and q.y == 0.0
    return math.atan2(2.0 * q.w * q.z, 1.0 - 2.0 * q.z * q.z)


def same_angle(a: float, b: float) -> bool:
    return abs(math.remainder(a - b, 2 * math.pi)) < 1e-9


def headers(message: Any) -> list[Any]:
    if hasattr(message, "markers"):
        return [m.header for m in message.markers]
    return [message.header]


# -- every message of one payload ------------------------------------------------------------------


def test_every_output_decodes_into_its_type_with_the_capture_stamp_and_the_mapped_frame() -> None:
    step = RosBridgeStep(frame_names={"robot": "base_link"})
    items = decoded(step(groups.encode(sample_groups()), "groups/r1"))
    keys = [key for key, _, _ in items]
    assert keys == [
        "ros/r1/people/poses",
        "ros/r1/people/tracked",
        "ros/r1/groups/tracked",
        "ros/r1/humans/groups",
        "ros/r1/humans/groups",  # one hri_msgs/Group per confirmed group
        "ros/r1/markers",
    ]
    for key, typename, message in items:
        assert typename == TOPIC_TYPES[key.removeprefix("ros/r1/")] == message.__msgtype__
        for head in headers(message):
            assert stamp_ns_of(head.stamp) == STAMP and head.frame_id == "base_link", key


def test_unmapped_frames_keep_their_name_and_the_prefix_takes_the_robot() -> None:
    step = RosBridgeStep(prefix="fleet/{robot}/growl", frame_names={"robot": "base_link"})
    items = decoded(step(groups.encode(sample_groups(robot="amr-2", frame_id="salsa_ps")), "groups/amr-2"))
    assert {key for key, _, _ in items} == {f"fleet/amr-2/growl/{topic}" for topic in TOPIC_TYPES}
    assert {head.frame_id for _, _, message in items for head in headers(message)} == {"salsa_ps"}
    top = RosBridgeStep(prefix="")(groups.encode(sample_groups()), "groups/r1")
    assert top[0].key == "people/poses"


def test_people_as_poses_and_tracked_people() -> None:
    msg = sample_groups()
    samples = {s.topic: s for s in ros_samples(msg)}
    poses = samples["people/poses"].message.poses
    assert len(poses) == len(msg.people)
    for pose, p in zip(poses, msg.people, strict=True):
        assert (pose.position.x, pose.position.y, pose.position.z) == (p.x, p.y, 0.0)
        assert same_angle(yaw_of(pose.orientation), p.theta)
    tracked = decoded(RosBridgeStep()(groups.encode(msg), "groups/r1"))[1][2]
    assert tracked.seq == 41 and [t.track_id for t in tracked.people] == [p.id for p in msg.people]
    for t, p in zip(tracked.people, msg.people, strict=True):
        assert same_angle(yaw_of(t.pose.orientation), p.theta) and t.pose.position.x == p.x
        if p.track is None:
            assert (t.velocity.x, t.velocity.y, stamp_ns_of(t.age)) == (0.0, 0.0, 0)
        else:
            assert (t.velocity.x, t.velocity.y, t.velocity.z) == (p.track.vx, p.track.vy, 0.0)
            assert stamp_ns_of(t.age) == round(p.track.age_s * 1e9)


def test_tracked_groups_hold_confirmed_then_tentative_and_hri_groups_only_confirmed() -> None:
    items = decoded(RosBridgeStep()(groups.encode(sample_groups()), "groups/r1"))
    array = items[2][2]
    assert array.seq == 41
    assert [(g.group_id, g.tentative) for g in array.groups] == [("g3", False), ("g9", False), ("g11", True)]
    g3, g9, g11 = array.groups
    assert g3.member_ids == ["t1", "t2"] and g9.member_ids == ["t3", "t4"] and g11.member_ids == ["t5", "t6"]
    assert stamp_ns_of(g3.age) == 4_000_000_000 and stamp_ns_of(g9.age) == 1_250_000_000
    assert (g9.center.x, g9.center.y, g9.center.z) == (4.4, 1.1, 0.0)
    assert g3.confidence == pytest.approx(0.8) and math.isnan(g9.confidence)  # float32 on the wire
    hri = [message for key, _, message in items if key.endswith("humans/groups")]
    assert [(h.group_id, h.members) for h in hri] == [("g3", ["t1", "t2"]), ("g9", ["t3", "t4"])]


def test_an_empty_frame_still_says_so() -> None:
    empty = Groups("r1", 7, STAMP, (), (), MODEL, 1.0)
    items = decoded(RosBridgeStep()(groups.encode(empty), "groups/r1"))
    by_key = {key: message for key, _, message in items}
    assert "ros/r1/humans/groups" not in by_key  # no group, no hri sample; groups/tracked says "none"
    assert by_key["ros/r1/people/poses"].poses == [] and by_key["ros/r1/groups/tracked"].groups == []
    assert [m.action for m in by_key["ros/r1/markers"].markers] == [
        markers.message_class("visualization_msgs/msg/Marker").DELETEALL
    ]


# -- markers ---------------------------------------------------------------------------------------


def marker_message(msg: Groups) -> Any:
    return decoded(RosBridgeStep()(groups.encode(msg), f"groups/{msg.robot}"))[-1][2]


def by_ns(array: Any) -> dict[str, list[Any]]:
    out: dict[str, list[Any]] = {}
    for m in array.markers:
        out.setdefault(m.ns, []).append(m)
    return out


def test_markers_clear_first_then_draw_people_arrows_circles_and_ids() -> None:
    msg = sample_groups()
    array = marker_message(msg)
    M = markers.message_class("visualization_msgs/msg/Marker")
    first = array.markers[0]
    assert (first.action, first.ns) == (M.DELETEALL, "")  # empty ns: RViz clears every namespace
    assert all(m.action == M.ADD for m in array.markers[1:])
    ns = by_ns(array)
    n_people, n_groups = len(msg.people), len(msg.groups) + len(msg.tentative)
    assert len(array.markers) == 1 + 3 * n_people + 2 * n_groups
    assert {m.type for m in ns["people"]} == {M.CYLINDER} and len(ns["people"]) == n_people
    assert {m.type for m in ns["facing"]} == {M.ARROW} and len(ns["facing"]) == n_people
    assert {m.type for m in ns["groups"]} == {M.LINE_STRIP} and len(ns["groups"]) == n_groups
    assert {m.type for m in ns["person_ids"] + ns["group_ids"]} == {M.TEXT_VIEW_FACING}
    assert [m.text for m in ns["person_ids"]] == [p.id for p in msg.people]
    assert [m.text for m in ns["group_ids"]] == ["g3", "g9", "g11?"]  # tentative marked
    for space in ns.values():
        assert len({m.id for m in space}) == len(space)  # no marker replaces another
    for arrow, p in zip(ns["facing"], msg.people, strict=True):
        assert same_angle(yaw_of(arrow.pose.orientation), p.theta) and arrow.pose.position.x == p.x
    positions = {p.id: (p.x, p.y) for p in msg.people}
    for circle, g in zip(ns["groups"], (*msg.groups, *msg.tentative), strict=True):
        ring = [(pt.x, pt.y) for pt in circle.points]
        assert ring[0] == pytest.approx(ring[-1])  # closed
        radius = [math.hypot(x - g.center[0], y - g.center[1]) for x, y in ring]
        assert min(radius) == pytest.approx(max(radius))
        for member in g.members:  # every member inside its circle
            assert math.hypot(positions[member][0] - g.center[0], positions[member][1] - g.center[1]) < radius[0]


def colour_tuple(c: Any) -> tuple[int, int, int]:
    return (round(c.r * 255), round(c.g * 255), round(c.b * 255))


def test_marker_ids_and_colours_are_stable_per_track() -> None:
    before = by_ns(marker_message(sample_groups()))
    # next frame: people in another order, one gone, one new, a new group id appears
    old = sample_groups()
    crowd = (old.people[3], old.people[0], old.people[1], old.people[2], person("t8", 0.0, -3.0, 0.0))
    later = Groups(
        "r1", 42, STAMP + 100_000_000, crowd, (old.groups[1], GroupEntry("g4", ("t1", "t2"), 0.7, (2.0, 0.0))), MODEL, 3.0
    )
    after = by_ns(marker_message(later))
    for space in ("people", "facing", "person_ids"):
        ids_before = {m.id for m in before[space]}
        ids_after = {pid: m.id for pid, m in zip([p.id for p in crowd], after[space], strict=True)}
        for pid in ("t1", "t2", "t3", "t4"):
            assert ids_after[pid] in ids_before
        assert ids_after["t1"] == before[space][0].id and ids_after["t4"] == before[space][3].id
    assert after["groups"][0].id == before["groups"][1].id  # g9 keeps its marker id
    colours = {m.text: colour_tuple(m.color) for m in after["group_ids"]}
    assert colours == {"g9": group_colour("g9"), "g4": group_colour("g4")}  # the PNG viewer's colour per group id
    people_colours = {pid: colour_tuple(m.color) for pid, m in zip([p.id for p in crowd], after["people"], strict=True)}
    assert people_colours["t3"] == people_colours["t4"] == group_colour("g9")
    assert people_colours["t1"] == group_colour("g4") and people_colours["t8"] == GREY


def test_colliding_marker_ids_move_to_the_next_free_one() -> None:
    a, b = "t599430bd25", "tf7633dd321"  # two track ids with the same 31-bit CRC-32 (found by a birthday search)
    h = zlib.crc32(a.encode()) & markers.MAX_MARKER_ID
    assert zlib.crc32(b.encode()) & markers.MAX_MARKER_ID == h
    ids = markers.stable_marker_ids([b, a, "t0"])
    assert len(set(ids.values())) == 3
    first, second = sorted((a, b))
    assert ids[first] == h and ids[second] == h + 1
    assert markers.stable_marker_ids([a, b]) == markers.stable_marker_ids([b, a])


# -- bad input ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("data", "needle"),
    [
        (b"\xc1\x00garbage", "groups/r1: "),
        (b"", "empty payload"),
        (people.encode(people.People("r1", 1, STAMP, ())), "expected schema 'growl.groups'"),
        (groups.encode(sample_groups())[:-7], "groups/r1: "),
        (groups.encode(sample_groups(robot="r2")), "growl.groups.robot is 'r2'"),
    ],
)
def test_a_bad_payload_is_refused_naming_the_key(data: bytes, needle: str) -> None:
    with pytest.raises(MessageError) as err:
        RosBridgeStep()(data, "groups/r1")
    assert str(err.value).startswith("groups/r1: ") and needle in str(err.value)


def test_a_bad_prefix_is_refused_naming_the_chunk() -> None:
    with pytest.raises(ValueError, match="'a b'"):
        RosBridgeStep(prefix="ros/a b/{robot}")
    with pytest.raises(ValueError, match=r"'\*'"):
        check_prefix("ros/*")
    assert check_prefix("ros/{robot}") == "ros/{robot}"


# -- the command line ----------------------------------------------------------------------------------


def parse(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    return parser.parse_args(list(argv))


def test_frame_names_parse_and_bad_ones_are_named() -> None:
    assert parse_frame_names(["robot=base_link", " odom = map "]) == {"robot": "base_link", "odom": "map"}
    for bad in ("robot", "=base_link", "robot=", "robot=base link"):
        with pytest.raises(ValueError, match="--frame-name expects FRAME=ROS_FRAME"):
            parse_frame_names([bad])
    with pytest.raises(ValueError, match="named twice"):
        parse_frame_names(["robot=a", "robot=b"])


def test_several_robots_need_the_robot_in_the_prefix() -> None:
    assert selection_from_args(parse("--robot", "*")).every
    assert selection_from_args(parse("--robot", "a,b")).robots == ("a", "b")
    assert selection_from_args(parse("--robot", "a", "--ros-prefix", "growl_ros")).robots == ("a",)
    with pytest.raises(SystemExit, match=r"has no \{robot\}"):
        selection_from_args(parse("--robot", "*", "--ros-prefix", "growl_ros"))
    with pytest.raises(SystemExit, match="--ros-prefix 'ros/a b'"):
        selection_from_args(parse("--robot", "a", "--ros-prefix", "ros/a b"))


def test_a_prefix_written_as_a_ros_topic_is_the_bridge_s_key() -> None:
    # zenoh-bridge-ros2dds maps ROS topic /bot1/ros/r1/markers to key bot1/ros/r1/markers
    args = parse("--robot", "a,b", "--ros-prefix", "/bot1/ros/{robot}/")
    assert args.ros_prefix == "bot1/ros/{robot}" and selection_from_args(args).robots == ("a", "b")
    assert parse().ros_prefix == "ros/{robot}"


def test_a_bad_environment_value_is_named_not_a_traceback(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("GROWL_MAX_ROBOTS", "many")
    with pytest.raises(SystemExit, match=r"env GROWL_MAX_ROBOTS must be an integer, got 'many'"):
        parse()
    monkeypatch.setenv("GROWL_MAX_ROBOTS", "8")
    assert parse().max_robots == 8


# -- the benchmark -------------------------------------------------------------------------------------


def test_the_benchmark_measures_every_size_and_renders_from_its_data() -> None:
    from benchmarks.bench_ros_bridge import payload, ros_bridge_data, ros_bridge_section

    data = ros_bridge_data(repeats=1, sizes=(6, 9), scenes_per_size=2)
    assert [r["people"] for r in data["rows"]] == [6, 9] and all(r["timings_per_stage"] == 2 for r in data["rows"])
    assert all(r["cdr_bytes"] > 0 and r["step_ms"] > 0 for r in data["rows"])
    text = ros_bridge_section(data)
    assert "| 6 |" in text and "| 9 |" in text and "python -m benchmarks.bench_ros_bridge --repeats 1" in text
    msg = payload(6, 0, np.random.default_rng(0))
    assert len(msg.people) == 6 and groups.decode(groups.encode(msg)) == msg  # a valid payload
    with pytest.raises(ValueError, match="need repeats >= 1"):
        ros_bridge_data(repeats=0)
