"""The ROS 2 output adapter as a real process on the loopback: a router on a free port, the adapter
serving every robot (``--robot '*'``) of a private namespace, the test putting growl.groups payloads
of two robots (and garbage) on ``groups/<robot>`` and subscribing to ``ros/<robot>/**``.

Every sample that arrives must carry ``application/cdr;<type>`` and decode with rosbags into that
type, with the stamp of the payload it came from (each robot's stamps are its own, so a sample under
the wrong robot's prefix would show) and the mapped frame. Readiness is the adapter's liveliness
token; the wait for samples is bounded. Last, deploy/start.sh starts the adapter beside the grouper
when ``GROWL_ROS_OUT=1`` and deploy/stop.sh stops it.
"""

from __future__ import annotations

import subprocess
import threading
import time
import uuid
from typing import Any

import pytest

from common.health import service_infos
from common.messages import groups
from common.messages.groups import GroupEntry, GroupModel, Groups
from common.messages.people import PersonEntry, TrackInfo
from common.paths import code_root
from common.ros.group_messages import TOPIC_TYPES
from common.ros.types import deserialize, stamp_ns_of, typename_of_encoding
from common.runtime.local_pipeline import Deployment, LocalPipeline, ServiceFailed, parse_stop_report

SEQS = range(1, 4)
PAYLOAD_EVERY_S = 0.1
DEADLINE_S = 20.0


def stamp_of(robot_index: int, seq: int) -> int:
    return 1_766_000_000_000_000_000 + robot_index * 10**12 + seq * 100_000_000


def payload(robot: str, robot_index: int, seq: int) -> bytes:
    crowd = (
        PersonEntry("t1", 2.0, 0.4, -2.6, track=TrackInfo(1.0 + seq, 10, 0.1, 0.0)),
        PersonEntry("t2", 2.0, -0.5, 2.4, track=TrackInfo(2.0, 20, 0.0, 0.0)),
        PersonEntry(f"t{10 + seq}", 4.5, 1.5, 0.3),
    )
    group = GroupEntry("g1", ("t1", "t2"), 0.9, (2.0, -0.05), 0, 0.5 * seq)
    msg = Groups(robot, seq, stamp_of(robot_index, seq), crowd, (group,), GroupModel("proximity", "m", ""), 5.0)
    return groups.encode(msg)


class Received:
    """Every sample under the subscription, as (key, encoding, bytes)."""

    def __init__(self) -> None:
        self.items: list[tuple[str, str, bytes]] = []
        self.lock = threading.Lock()

    def __call__(self, sample: Any) -> None:
        with self.lock:
            self.items.append((str(sample.key_expr), str(sample.encoding), sample.payload.to_bytes()))

    def snapshot(self) -> list[tuple[str, str, bytes]]:
        with self.lock:
            return list(self.items)


def markers_seen(received: Received, robot: str) -> set[int]:
    """The stamps of the marker arrays received for ``robot``."""
    out = set()
    for key, _, data in received.snapshot():
        if key == f"ros/{robot}/markers":
            out.add(stamp_ns_of(deserialize(data, "visualization_msgs/msg/MarkerArray", key).markers[0].header.stamp))
    return out


def test_the_adapter_process_publishes_cdr_that_rosbags_decodes(tmp_path) -> None:
    p = LocalPipeline(tmp_path, prefix="rb")
    robots = (f"ra{uuid.uuid4().hex[:6]}", f"rb{uuid.uuid4().hex[:6]}")
    received = Received()
    subs = []
    try:
        p.start_router()
        p.start("ros_bridge", "-m", "services.ros_bridge", "--robot", "*", "--frame-name", "robot=base_link")
        try:
            p.wait_services({"ros_bridge"}, 30)
        except ServiceFailed as exc:
            pytest.fail(str(exc))
        assert p.session is not None
        subs = [p.session.declare_subscriber(f"ros/{robot}/**", received) for robot in robots]
        pubs = [p.session.declare_publisher(f"groups/{robot}") for robot in robots]
        wanted = {i: {stamp_of(i, seq) for seq in SEQS} for i in range(len(robots))}
        deadline = time.monotonic() + DEADLINE_S
        # put each payload until its markers come back (the first may go before the routes are up),
        # with garbage before it that must be rejected without losing the valid payload after it
        for seq in SEQS:
            while not all(stamp_of(i, seq) in markers_seen(received, r) for i, r in enumerate(robots)):
                if time.monotonic() > deadline:
                    pytest.fail(f"no markers of seq {seq} after {DEADLINE_S} s\n{p.log_text('ros_bridge')}")
                for i, (robot, pub) in enumerate(zip(robots, pubs, strict=True)):
                    if stamp_of(i, seq) not in markers_seen(received, robot):
                        pub.put(b"\x93not a groups payload")
                        time.sleep(0.02)  # the adapter takes the newest valid payload of a robot: garbage first
                        pub.put(payload(robot, i, seq))
                time.sleep(PAYLOAD_EVERY_S)
        infos = service_infos(p.session, p.keys)
    finally:
        for sub in subs:
            sub.undeclare()
        codes = p.stop_all()
    assert codes.get("ros_bridge") == 0, p.log_text("ros_bridge")

    items = received.snapshot()
    topics_seen: dict[str, set[str]] = {robot: set() for robot in robots}
    for key, encoding, data in items:
        robot = key.split("/")[1]
        index = robots.index(robot)
        topic = key.removeprefix(f"ros/{robot}/")
        typename = typename_of_encoding(encoding)
        assert typename == TOPIC_TYPES[topic], f"{key}: encoding {encoding!r}"
        assert encoding == f"application/cdr;{typename}"
        message = deserialize(data, typename, key)
        assert message.__msgtype__ == typename
        heads = [m.header for m in message.markers] if topic == "markers" else [message.header]
        for head in heads:
            assert stamp_ns_of(head.stamp) in wanted[index], f"{key}: stamp of no payload of {robot}"
            assert head.frame_id == "base_link"
        if hasattr(message, "seq"):
            assert stamp_ns_of(message.header.stamp) == stamp_of(index, message.seq)
        if topic == "humans/groups":
            assert (message.group_id, message.members) == ("g1", ["t1", "t2"])
        topics_seen[robot].add(topic)
    for robot in robots:
        assert topics_seen[robot] == set(TOPIC_TYPES), robot
        assert markers_seen(received, robot) >= wanted[robots.index(robot)]
    info = infos["ros_bridge"]
    assert not isinstance(info, dict), info
    assert info.counters["rejected"] >= 1 and info.counters["published"] >= len(robots) * len(SEQS)
    assert info.last_rejection is not None and info.last_rejection.startswith(tuple(f"groups/{r}: growl.groups" for r in robots))


def test_start_sh_runs_the_adapter_when_asked_and_stop_sh_stops_it(tmp_path) -> None:
    deployment = Deployment(tmp_path / "run")
    env = {**deployment.env, "GROWL_ROS_OUT": "1", "GROWL_METHOD": "proximity", "GROWL_SPARES": "0"}
    script = code_root() / "deploy"
    try:
        started = subprocess.run(
            ["bash", str(script / "start.sh"), "--only", "grouper"], env=env, capture_output=True, text=True, timeout=90
        )
        assert started.returncode == 0, started.stdout + started.stderr
        alive = [line for line in started.stdout.splitlines() if ": alive pid " in line]
        assert sorted(line.split(":")[0] for line in alive) == ["grouper", "ros_bridge"], started.stdout
        assert (tmp_path / "run" / "ros_bridge.pid").is_file()
    finally:
        stopped = subprocess.run(["bash", str(script / "stop.sh")], env=env, capture_output=True, text=True, timeout=60)
    report = parse_stop_report(stopped.stdout)
    assert stopped.returncode == 0 and report["ros_bridge"]["how"] == "exit code 0", stopped.stdout + stopped.stderr
