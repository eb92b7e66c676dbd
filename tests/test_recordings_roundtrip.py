"""Record -> replay on Zenoh: the groups of a recorded demo run come back frame for frame.

Router, the three services and ``python -m services.sources record`` run as separate processes on a
free loopback port with a private namespace; the demo camera sends a short continuous-world run
slowly enough that no stage drops a frame. The recorder is stopped with SIGTERM (its file must be
complete after it), the services are restarted as new processes (their trackers start from scratch,
as in the recorded run), and ``bag --rate max`` plays the file back. Every recorded groups payload
(read from the file's ``payload/groups`` topic) must have a replayed payload of the same seq with the
same people ids, the same confirmed and tentative group ids and the same members.
"""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from common.messages import groups
from common.runtime.local_pipeline import GroupsWatch, LocalPipeline, ServiceFailed

SERVICES = ("detector", "orientation", "grouper")
FRAMES = 24  # 6 s of the continuous world at RATE: people are tracked and groups confirmed within it
RATE = 4.0  # frames per second: the three services on two shared cores keep up, so none is dropped


def start_services(p: LocalPipeline) -> None:
    p.start("detector", "-m", "services.detector", "--backend", "depth")
    p.start("orientation", "-m", "services.orientation")
    p.start("grouper", "-m", "services.grouper", "--method", "growl")
    try:
        p.wait_services(set(SERVICES), 90)
    except ServiceFailed as exc:
        pytest.fail(str(exc))


def wait_until(predicate, timeout_s: float, what: str, p: LocalPipeline) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.05)
    logs = "\n".join(f"--- {name}\n{p.log_text(name)[-1500:]}" for name in p.logs)
    pytest.fail(f"timed out after {timeout_s} s waiting for {what}\n{logs}")


def seqs_seen(watch: GroupsWatch) -> set[int]:
    with watch.lock:
        return {msg.seq for _, msg in watch.items}


def recorded_groups(path: Path, robot: str) -> list[groups.Groups]:
    from rosbags.highlevel import AnyReader

    from services.sources.recording import RecordTopics

    with AnyReader([path]) as reader:
        connections = [c for c in reader.connections if c.topic == RecordTopics(robot).payload("groups")]
        return [
            groups.decode(np.asarray(reader.deserialize(raw, c.msgtype).data, dtype=np.uint8).tobytes())
            for c, _, raw in reader.messages(connections=connections)
        ]


def summary(g: groups.Groups) -> tuple:
    """What must be reproduced: who is there and the tracked groups (ids and members)."""
    return (
        tuple(x.id for x in g.people),
        tuple((e.id, e.members) for e in g.groups),
        tuple((e.id, e.members) for e in g.tentative),
    )


@pytest.mark.slow
def test_a_recorded_demo_replays_to_the_same_groups(tmp_path):
    p = LocalPipeline(tmp_path / "logs", prefix="rec")
    out = tmp_path / "run.mcap"
    try:
        p.start_router()
        start_services(p)
        assert p.session is not None
        recorded_watch = GroupsWatch(p.session, p.keys.groups)
        p.start("record", "-m", "services.sources", "record", "--out", str(out), "--duration", "90")
        wait_until(lambda: "recording " in p.log_text("record"), 30, "the recorder to subscribe", p)
        demo = p.start("demo", "-m", "services.sources", "demo", "--frames", str(FRAMES), "--rate", str(RATE), "--seed", "3")
        wait_until(lambda: FRAMES - 1 in seqs_seen(recorded_watch), 60, f"the groups of frame {FRAMES - 1}", p)
        assert demo.wait(10) == 0, p.log_text("demo")
        time.sleep(0.5)  # the recorder's own subscription delivers the last groups about when the test's does
        assert p.stop("record") == 0, p.log_text("record")  # SIGTERM: the file must be complete after it
        recorded_watch.sub.undeclare()
        for name in SERVICES:
            assert p.stop(name) == 0, p.log_text(name)

        start_services(p)  # new processes: trackers from scratch, as when the run was recorded
        replay_watch = GroupsWatch(p.session, p.keys.groups)
        bag = p.start("bag", "-m", "services.sources", "bag", str(out), "--rate", "max")
        try:
            assert bag.wait(90) == 0, p.log_text("bag")
        except subprocess.TimeoutExpired:
            pytest.fail(f"bag did not finish:\n{p.log_text('bag')}")
        wait_until(lambda: FRAMES - 1 in seqs_seen(replay_watch), 10, "the replayed groups of the last frame", p)
        with replay_watch.lock:
            replayed = {msg.seq: msg for _, msg in replay_watch.items}
    finally:
        p.stop_all()

    recorded = recorded_groups(out, p.keys.robot)
    assert [g.seq for g in recorded] == list(range(FRAMES)), "the recording misses frames (or the services dropped some)"
    assert sum(len(g.groups) for g in recorded) > 0, "no confirmed group in the recorded run: nothing to compare"
    assert "played 24 frames" in p.log_text("bag") and "0 groups timeouts" in p.log_text("bag"), p.log_text("bag")
    differing = [
        (g.seq, summary(g), summary(replayed[g.seq]) if g.seq in replayed else None)
        for g in recorded
        if g.seq not in replayed or summary(replayed[g.seq]) != summary(g)
    ]
    assert not differing, f"frames whose replayed groups differ (seq, recorded, replayed): {differing}"
    assert all(replayed[g.seq].stamp_ns == g.stamp_ns for g in recorded), "replayed stamps differ from the recorded ones"


def test_bag_loops_at_the_original_pace_with_seqs_and_stamps_going_on(tmp_path):
    """``bag --loop --rate original`` on a 3-frame recording (stamps 100 ms apart): the frames come
    back pass after pass with seqs 0, 1, 2, ... and stamps 100 ms apart throughout, each pass the
    recorded frames again; SIGTERM ends it with status 0."""
    from common.camera import DEFAULT_CAMERA
    from common.messages import camera_frame
    from services.sources.demo_camera import DemoWorld, camera_frame_message
    from tests.test_recordings import T0, record, stamp

    frames = DemoWorld(seed=1, rate_hz=10.0, render_scale=0.5).frames()
    payloads = [camera_frame.encode(camera_frame_message(next(frames), "r1", i, stamp(i), DEFAULT_CAMERA)) for i in range(3)]
    path = record(tmp_path / "three.mcap", payloads)
    p = LocalPipeline(tmp_path / "logs", prefix="loop")
    got: list[bytes] = []
    try:
        p.start_router()
        assert p.session is not None
        sub = p.session.declare_subscriber(p.keys.camera_frame, lambda sample: got.append(sample.payload.to_bytes()))
        p.start("bag", "-m", "services.sources", "bag", str(path), "--loop", "--rate", "original")
        wait_until(lambda: len(got) >= 8, 30, "8 looped frames", p)
        assert p.stop("bag") == 0, p.log_text("bag")
        sub.undeclare()
    finally:
        p.stop_all()
    played = [camera_frame.decode(data) for data in got]
    assert [f.seq for f in played] == list(range(len(played)))
    assert [f.stamp_ns for f in played] == [T0 + i * 100_000_000 for i in range(len(played))]
    recorded = [camera_frame.decode(data) for data in payloads]
    for i, f in enumerate(played):
        assert f.truth == recorded[i % 3].truth and np.array_equal(f.depth_mm, recorded[i % 3].depth_mm), f"frame {i}"
