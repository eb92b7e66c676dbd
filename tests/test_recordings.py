"""Recordings without Zenoh: what ``record`` writes (every message decodes with rosbags into its
connection's type, stamped with the capture stamp; payloads kept byte for byte), how it writes (a
bad payload skipped and counted, the final name only once finished), and what ``bag`` plays from a
recording and from a RealSense-style rosbag2 directory; bad files and topics give one clear line and
exit status 2. The round trip through the running services is tests/test_recordings_roundtrip.py."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from common.camera import DEFAULT_CAMERA
from common.cli import dispatch
from common.detection import Detection
from common.messages import camera_frame, detections, groups, people
from common.messages.groups import GroupEntry, GroupModel, Groups
from common.messages.people import PersonEntry, TrackInfo
from common.ros.images import array_to_image, camera_info
from common.ros.types import header, serialize, stamp_ns_of, typestore
from services.sources.__main__ import COMMANDS
from services.sources.bag_player import BagError, BagOptions, BagSource, frame_payload
from services.sources.demo_camera import DemoWorld, camera_frame_message
from services.sources.recording import McapRecording, RecordTopics, product_records

ROBOT = "r1"
T0 = 1_766_000_000_000_000_000  # capture stamps: T0 + seq * 100 ms
TOPICS = RecordTopics(ROBOT)
CAMERA_KEY, DETECTIONS_KEY, PEOPLE_KEY, GROUPS_KEY = (
    f"growl/{ROBOT}/camera/rgbd",
    f"growl/{ROBOT}/detections",
    f"growl/{ROBOT}/people",
    f"groups/{ROBOT}",
)


def stamp(seq: int) -> int:
    return T0 + seq * 100_000_000


@pytest.fixture(scope="module")
def camera_payloads() -> list[bytes]:
    """Four demo camera frames (JPEG colour, raw depth, truth), seqs 0..3."""
    frames = DemoWorld(seed=0, rate_hz=10.0, render_scale=0.5).frames()
    return [camera_frame.encode(camera_frame_message(next(frames), ROBOT, seq, stamp(seq), DEFAULT_CAMERA)) for seq in range(4)]


def detections_payload(seq: int) -> bytes:
    box = (100.0, 80.0, 160.0, 300.0)
    return detections.encode(detections.Detections(ROBOT, seq, stamp(seq), DEFAULT_CAMERA.to_dict(), (Detection(box, 0.9),)))


def person(pid: str, x: float, y: float) -> PersonEntry:
    return PersonEntry(pid, x, y, 0.5, track=TrackInfo(age_s=1.5, hits=12, vx=0.1, vy=0.0))


def people_payload(seq: int) -> bytes:
    return people.encode(people.People(ROBOT, seq, stamp(seq), (person("t1", 2.0, 0.3), person("t2", 2.1, -0.4))))


def groups_payload(seq: int) -> bytes:
    crowd = (person("t1", 2.0, 0.3), person("t2", 2.1, -0.4), person("t3", 4.0, 1.0))
    group = GroupEntry("g1", ("t1", "t2"), 0.8, (2.05, -0.05), first_seen_ns=stamp(0), age_s=0.1 * seq)
    return groups.encode(Groups(ROBOT, seq, stamp(seq), crowd, (group,), GroupModel("growl", "m", "0" * 64), latency_ms=12.0))


def record(path: Path, camera_payloads: list[bytes], **kwargs: Any) -> Path:
    """A recording of the demo frames and a detections, people and groups payload per frame."""
    recording = McapRecording(path, **kwargs)
    for seq, data in enumerate(camera_payloads):
        for kind, key, payload in (
            ("camera", CAMERA_KEY, data),
            ("detections", DETECTIONS_KEY, detections_payload(seq)),
            ("people", PEOPLE_KEY, people_payload(seq)),
            ("groups", GROUPS_KEY, groups_payload(seq)),
        ):
            for rec in product_records(kind, payload, key, TOPICS):
                recording.write(rec, stamp(seq) + 30_000_000)  # received 30 ms after capture
    return recording.close()


def read_all(path: Path) -> list[tuple[str, str, Any]]:
    """``(topic, connection type, message)`` of every message, decoded with the file's own definitions."""
    from rosbags.highlevel import AnyReader

    with AnyReader([path]) as reader:
        return [(c.topic, c.msgtype, reader.deserialize(raw, c.msgtype)) for c, _, raw in reader.messages()]


def headers_of(message: Any) -> list[Any]:
    """The headers a message carries: its own, or each marker's for a MarkerArray."""
    if hasattr(message, "header"):
        return [message.header]
    return [m.header for m in message.markers]


def test_every_recorded_message_decodes_into_its_type_with_the_capture_stamp(tmp_path, camera_payloads):
    path = record(tmp_path / "run.mcap", camera_payloads)
    assert path.is_file() and not list(tmp_path.glob(".run.mcap*")), "the staging folder is left behind"
    messages = read_all(path)
    by_topic: dict[str, list[Any]] = {}
    for topic, typename, msg in messages:
        assert msg.__msgtype__ == typename, f"{topic}: decoded as {msg.__msgtype__}, connection says {typename}"
        by_topic.setdefault(topic, []).append(msg)
    expected = {
        TOPICS.depth: 4, TOPICS.depth_info: 4, TOPICS.colour: 4, TOPICS.colour_info: 4,
        **{TOPICS.payload(kind): 4 for kind in ("camera", "detections", "people", "groups")},
        **{TOPICS.ros(t): 4 for t in ("people/poses", "people/tracked", "groups/tracked", "humans/groups", "markers")},
    }  # fmt: skip
    assert {t: len(m) for t, m in by_topic.items()} == expected
    for topic, msgs in by_topic.items():  # the n-th message of every topic belongs to frame n
        for seq, msg in enumerate(msgs):
            assert {stamp_ns_of(h.stamp) for h in headers_of(msg)} == {stamp(seq)}, f"{topic} #{seq}: not the capture stamp"
    for seq, data in enumerate(camera_payloads):
        original = camera_frame.decode(data)
        depth = by_topic[TOPICS.depth][seq]
        assert (depth.encoding, depth.width, depth.height) == ("16UC1", original.camera["width"], original.camera["height"])
        assert np.array_equal(np.frombuffer(depth.data.tobytes(), "<u2").reshape(original.depth_mm.shape), original.depth_mm)
        jpeg = camera_frame.codec.unpack(data, camera_frame.SCHEMA, camera_frame.VERSION)["rgb"]["data"]
        assert by_topic[TOPICS.colour][seq].data.tobytes() == jpeg, "the colour JPEG was re-encoded"
        assert by_topic[TOPICS.depth_info][seq].k[0] == original.camera["fx"]
    for kind, make in (("detections", detections_payload), ("people", people_payload), ("groups", groups_payload)):
        for seq, msg in enumerate(by_topic[TOPICS.payload(kind)]):
            assert msg.data.tobytes() == make(seq), f"{kind} payload {seq} not kept byte for byte"
            assert msg.key == {"detections": DETECTIONS_KEY, "people": PEOPLE_KEY, "groups": GROUPS_KEY}[kind]
    hri = by_topic[TOPICS.ros("humans/groups")][0]
    assert (hri.group_id, list(hri.members)) == ("g1", ["t1", "t2"])


def test_a_rosbag2_directory_when_out_has_no_mcap_suffix(tmp_path, camera_payloads):
    path = record(tmp_path / "run", camera_payloads[:1], compress=False)
    assert sorted(p.name for p in path.iterdir()) == ["metadata.yaml", "run.mcap"]
    assert len(read_all(path)) == 5 + 1 + 1 + 6  # camera (4 + payload), detections, people, groups (payload + 5 ROS)


def test_the_file_has_its_name_only_once_finished_and_is_never_overwritten(tmp_path, camera_payloads):
    out = tmp_path / "run.mcap"
    recording = McapRecording(out)
    for rec in product_records("camera", camera_payloads[0], CAMERA_KEY, TOPICS):
        recording.write(rec, stamp(0))
    assert not out.exists() and [p.name for p in tmp_path.iterdir()] == [recording.staging.name]
    recording.abort()
    assert list(tmp_path.iterdir()) == []
    out.write_bytes(b"keep me")
    with pytest.raises(FileExistsError, match="exists already"):
        McapRecording(out)
    assert out.read_bytes() == b"keep me"


class FakeSample:
    def __init__(self, data: bytes) -> None:
        self.payload = self
        self.data = data

    def to_bytes(self) -> bytes:
        return self.data


def test_the_recorder_counts_and_skips_a_bad_payload(tmp_path, camera_payloads):
    from services.sources.cli.record import Recorder

    recording = McapRecording(tmp_path / "run.mcap")
    recorder = Recorder(recording, TOPICS, capacity=8)
    on_camera, on_groups = recorder.callback("camera", CAMERA_KEY), recorder.callback("groups", GROUPS_KEY)
    on_camera(FakeSample(b"\x81\xa6schema\xa4nope"))
    on_camera(FakeSample(camera_payloads[0]))
    on_groups(FakeSample(groups_payload(0)[:-7]))
    on_groups(FakeSample(groups_payload(1)))
    recorder.finish()
    recording.close()
    assert dict(recorder.counts) == {"rejected_camera": 1, "camera": 1, "rejected_groups": 1, "groups": 1}
    topics = [topic for topic, _, _ in read_all(tmp_path / "run.mcap")]
    assert topics.count(TOPICS.depth) == 1 and topics.count(TOPICS.payload("groups")) == 1


def test_a_recording_plays_back_as_the_frames_it_recorded(tmp_path, camera_payloads):
    path = record(tmp_path / "run.mcap", camera_payloads)
    with BagSource(path, BagOptions(robot="other")) as source:
        assert (source.topics.depth, source.topics.rgb, source.topics.meta) == (
            TOPICS.depth,
            TOPICS.colour,
            TOPICS.payload("camera"),
        )
        played = list(source.frames())
    assert len(played) == len(camera_payloads)
    for data, p in zip(camera_payloads, played):
        original, replayed = camera_frame.decode(data), camera_frame.decode(frame_payload(p))
        assert (replayed.seq, replayed.stamp_ns, replayed.source, replayed.robot) == (
            original.seq,
            original.stamp_ns,
            original.source,
            "other",
        )
        assert replayed.camera == original.camera and replayed.truth == original.truth and replayed.odom == original.odom
        assert np.array_equal(replayed.depth_mm, original.depth_mm) and np.array_equal(replayed.rgb, original.rgb)
        unpack = camera_frame.codec.unpack
        assert (
            unpack(frame_payload(p), "growl.camera_frame", 1)["rgb"]["data"]
            == unpack(data, "growl.camera_frame", 1)["rgb"]["data"]
        )
    with BagSource(path, BagOptions(height_m=1.5)) as source:  # the mount given overrides the recorded one
        assert next(iter(source.frames())).frame.camera["height_m"] == 1.5


REALSENSE = ("/camera/camera/color/image_raw", "/camera/camera/aligned_depth_to_color/image_raw",
             "/camera/camera/aligned_depth_to_color/camera_info")  # fmt: skip


def realsense_bag(path: Path, n: int = 5, colour_offset_ns: int = 2_000_000) -> list[np.ndarray]:
    """A rosbag2 (sqlite3) directory as a RealSense driver records it: 30 fps bgr8 colour, aligned
    16UC1 depth (colour stamps a little later), the aligned camera info, and an IMU topic. Returns the depth images."""
    from rosbags.rosbag2 import Writer

    rng = np.random.default_rng(1)
    camera = {**DEFAULT_CAMERA.to_dict(), "width": 64, "height": 48, "cx": 32.0, "cy": 24.0, "fx": 60.0, "fy": 60.0}
    depths = []
    with Writer(path, version=9) as writer:
        store = typestore()
        rgb_c, depth_c, info_c = (writer.add_connection(t, m, typestore=store) for t, m in zip(REALSENSE, (
            "sensor_msgs/msg/Image", "sensor_msgs/msg/Image", "sensor_msgs/msg/CameraInfo")))  # fmt: skip
        imu_c = writer.add_connection("/camera/camera/imu", "std_msgs/msg/Header", typestore=store)
        for i in range(n):
            t = T0 + i * 33_333_333
            depth = rng.integers(500, 4000, (48, 64), dtype=np.uint16)
            depths.append(depth)
            bgr = rng.integers(0, 255, (48, 64, 3), dtype=np.uint8)
            writer.write(info_c, t, serialize(camera_info(camera, t, "camera_color_optical_frame")))
            writer.write(depth_c, t, serialize(array_to_image(depth, "16UC1", t, "camera_color_optical_frame")))
            writer.write(
                rgb_c,
                t + colour_offset_ns,
                serialize(array_to_image(bgr, "bgr8", t + colour_offset_ns, "camera_color_optical_frame")),
            )
            writer.write(imu_c, t, serialize(header(t, "imu")))
    return depths


def test_a_realsense_bag_plays_with_the_default_topics(tmp_path):
    path = tmp_path / "robot_bag"
    depths = realsense_bag(path)
    with BagSource(path, BagOptions(robot="r2", height_m=0.9, pitch_rad=0.1)) as source:
        assert (source.topics.rgb, source.topics.depth, source.topics.info, source.topics.meta) == (*REALSENSE, None)
        played = [p.frame for p in source.frames()]
    assert [f.seq for f in played] == list(range(len(depths)))
    assert [f.stamp_ns for f in played] == [T0 + i * 33_333_333 for i in range(len(depths))]
    assert all(np.array_equal(f.depth_mm, d) for f, d in zip(played, depths))
    assert {(f.robot, f.source, f.camera["height_m"], f.camera["pitch_rad"]) for f in played} == {
        ("r2", "bag:robot_bag", 0.9, 0.1)
    }
    assert played[0].rgb is not None and played[0].truth is None


def run_bag(*argv: str) -> tuple[int, str]:
    """``python -m services.sources bag ...`` in this process: (exit status, stderr)."""
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = dispatch("python -m services.sources", COMMANDS, None, ["bag", *argv])
    return code, err.getvalue()


def test_bad_files_and_topics_give_one_clear_line_and_status_2(tmp_path, camera_payloads):
    rosbag = tmp_path / "robot_bag"
    realsense_bag(rosbag, n=2)
    good = record(tmp_path / "run.mcap", camera_payloads[:2])
    truncated = tmp_path / "truncated.mcap"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 8)
    cases = [
        ((str(tmp_path / "absent.mcap"),), ["absent.mcap", "no such file"]),
        ((str(garbage),), ["garbage.mcap", "not a readable MCAP file"]),
        ((str(truncated),), ["truncated.mcap"]),
        ((str(rosbag), "--depth-topic", "/camera/depth/image_rect_raw"), [
            "has no topic /camera/depth/image_rect_raw (--depth-topic)",
            "/camera/camera/imu (std_msgs/msg/Header)",
            "/camera/camera/color/image_raw (sensor_msgs/msg/Image)",
        ]),
        ((str(rosbag), "--compressed"), ["/camera/camera/color/image_raw/compressed (--rgb-topic)"]),
        ((str(rosbag), "--depth-topic", REALSENSE[2]), [
            f"topic {REALSENSE[2]} (--depth-topic) holds sensor_msgs/msg/CameraInfo, expected sensor_msgs/msg/Image",
        ]),
        ((str(rosbag), "--rgb-topic", "/camera/camera/imu"), ["/camera/camera/imu (--rgb-topic) holds std_msgs/msg/Header"]),
        ((str(rosbag),), ["robot_bag is not a recording made by `record`", "--height-m M --pitch-deg DEG"]),
    ]  # fmt: skip
    for argv, wanted in cases:
        mount = ("--height-m", "1.1", "--pitch-deg", "5") if len(argv) > 1 or argv[0] != str(rosbag) else ()
        code, err = run_bag(*argv, *mount)
        assert code == 2, (argv, err)
        assert err.count("\n") == 1 and err.startswith("python -m services.sources bag: error: "), err
        for text in wanted:
            assert text in err, (argv, err)


def test_a_corrupt_file_stops_the_process_without_a_traceback(tmp_path):
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"not an mcap file at all" * 100)
    out = subprocess.run(
        [sys.executable, "-m", "services.sources", "bag", str(garbage)], capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 2, out.stderr
    assert "Traceback" not in out.stderr and f"{garbage}: not a readable MCAP file or rosbag2 directory" in out.stderr


def test_bag_source_refuses_a_file_of_several_recorded_robots(tmp_path, camera_payloads):
    recording = McapRecording(tmp_path / "two.mcap")
    for robot in ("a", "b"):
        for rec in product_records("camera", camera_payloads[0], f"growl/{robot}/camera/rgbd", RecordTopics(robot)):
            recording.write(rec, stamp(0))
    path = recording.close()
    with pytest.raises(BagError, match="records robots a, b: choose one with --depth-topic"):
        BagSource(path, BagOptions())
    with BagSource(path, BagOptions(depth_topic=RecordTopics("b").depth)) as source:
        assert source.topics.meta == RecordTopics("b").payload("camera") and len(list(source.frames())) == 1


def test_a_file_corrupt_inside_stops_with_the_file_named(tmp_path, camera_payloads):
    good = record(tmp_path / "run.mcap", camera_payloads)
    data = bytearray(good.read_bytes())
    for tenth in range(1, 7):  # inside the compressed chunks (the summary the reader opens with is at the end)
        at = len(data) * tenth // 10
        data[at : at + 500] = bytes(b ^ 0x5A for b in data[at : at + 500])
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    with BagSource(bad, BagOptions()) as source, pytest.raises(BagError, match=r"bad\.mcap: cannot read on after \d+ frames"):
        list(source.frames())


def test_frames_with_irregular_stamps_all_pair_whatever_order_the_file_holds(tmp_path, camera_payloads):
    """A camera that fell behind (steps of 140 ms, then 100 ms) recorded with each depth image before
    its colour image: every frame still pairs with the colour of its own stamp."""
    from dataclasses import replace

    stamps = [T0, T0 + 140_000_000, T0 + 280_000_000, T0 + 380_000_000]
    recording = McapRecording(tmp_path / "jitter.mcap")
    for data, at in zip(camera_payloads, stamps):
        payload = camera_frame.encode(replace(camera_frame.decode(data), stamp_ns=at))
        records = product_records("camera", payload, CAMERA_KEY, TOPICS)
        for rec in sorted(records, key=lambda r: r.topic != TOPICS.depth):  # depth first
            recording.write(rec, at)
    path = recording.close()
    with BagSource(path, BagOptions()) as source:
        played = [p.frame for p in source.frames()]
        counters = dict(source.pairer.counters)
    assert [f.stamp_ns for f in played] == stamps and [f.seq for f in played] == [0, 1, 2, 3]
    assert counters["unpaired_depth"] == counters["unpaired_colour"] == 0, counters


def test_the_file_reads_with_the_mcap_projects_own_reader(tmp_path, camera_payloads):
    """A second, independent MCAP parser (foxglove/mcap): ROS 2 profile, ros2msg schemas, CDR
    channels, zstd chunks it can open, the summary's counts, and every message a CDR sample of its
    schema's type."""
    from mcap.reader import make_reader

    from common.ros.types import deserialize

    path = record(tmp_path / "run.mcap", camera_payloads)
    with path.open("rb") as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None and {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
        count = 0
        for schema, channel, message in reader.iter_messages():
            decoded = deserialize(message.data, schema.name, channel.topic)
            assert {stamp_ns_of(h.stamp) for h in headers_of(decoded)} <= {stamp(seq) for seq in range(len(camera_payloads))}
            count += 1
        assert count == summary.statistics.message_count == len(read_all(path))


def test_record_refuses_an_existing_output_or_a_missing_folder(tmp_path):
    import contextlib
    import io

    existing = tmp_path / "run.mcap"
    existing.write_bytes(b"an earlier run")
    for out, wanted in ((existing, "exists already"), (tmp_path / "absent" / "run.mcap", "is not a directory")):
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            code = dispatch("python -m services.sources", COMMANDS, None, ["record", "--out", str(out), "--duration", "1"])
        assert code == 2 and wanted in err.getvalue() and str(out.parent) in err.getvalue(), err.getvalue()
    assert existing.read_bytes() == b"an earlier run"


def test_bad_options_are_refused_by_name_before_the_file_is_read(tmp_path, camera_payloads):
    rosbag = tmp_path / "robot_bag"
    realsense_bag(rosbag, n=2)
    cases = [  # each: one line naming the option and what was wrong, not a warning per frame then "no frame"
        (("--height-m", "20", "--pitch-deg", "5"), "--height-m (or env GROWL_CAMERA_HEIGHT) 20: the optical centre's height"),
        (("--height-m", "1.1", "--pitch-deg", "100"), "--pitch-deg: a downward tilt of 1.745 rad (100.0 deg) is outside +-1.5"),
        (("--height-m", "1.1", "--pitch-deg", "5", "--max-gap-ms", "-5"), "--max-gap-ms must be >= 0 milliseconds, got -5.0"),
        (("--height-m", "1.1", "--pitch-deg", "5", "--groups-timeout", "0"), "--groups-timeout must be > 0 seconds, got 0.0"),
        (("--height-m", "1.1", "--pitch-deg", "5", "--wait-subscriber", "-1"), "--wait-subscriber must be >= 0 seconds"),
    ]  # fmt: skip
    for argv, wanted in cases:
        code, err = run_bag(str(rosbag), *argv)
        assert code == 2 and err.count("\n") == 1 and wanted in err, (argv, err)
    assert "--groups-timeout" not in run_bag(str(rosbag), *cases[2][0])[1]  # only the option that is wrong


def test_a_directory_that_is_no_rosbag2_directory_says_so(tmp_path):
    folder = tmp_path / "frames"
    folder.mkdir()
    (folder / "0001.png").write_bytes(b"\x89PNG")
    code, err = run_bag(str(folder))
    assert code == 2 and f"{folder}: a directory without metadata.yaml, so not a rosbag2 directory" in err, err
    assert "it holds" not in err, err
    rosbag = tmp_path / "robot_bag"  # a bag that lost its metadata.yaml: its .db3 file plays alone
    realsense_bag(rosbag, n=2)
    (rosbag / "metadata.yaml").unlink()
    code, err = run_bag(str(rosbag), "--height-m", "1.1", "--pitch-deg", "5")
    assert code == 2 and "; it holds robot_bag.db3: give one of those files" in err, err


def test_naming_one_topic_of_a_recording_keeps_its_other_topics(tmp_path, camera_payloads):
    path = record(tmp_path / "run.mcap", camera_payloads[:2])
    code, err = run_bag(str(path), "--depth-topic", TOPICS.depth_info)
    assert code == 2 and f"topic {TOPICS.depth_info} (--depth-topic) holds sensor_msgs/msg/CameraInfo" in err, err
    assert "--info-topic" not in err and "/camera/camera/" not in err, err  # not RealSense's topics for the others
    code, err = run_bag(str(path), "--depth-topic", "/growl/r1/camera/depth/image")  # a typo: only it is missing
    assert code == 2 and "has no topic /growl/r1/camera/depth/image (--depth-topic);" in err, err


def test_a_recording_that_received_nothing_says_where_it_listened(tmp_path):
    import socket

    with socket.socket() as s:  # a loopback port nobody listens on: a peer session opens, nothing arrives
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = tmp_path / "empty.mcap"
    argv = ["record", "--out", str(out), "--duration", "0.5", "--connect", f"tcp/127.0.0.1:{port}", "--namespace", "nobody"]
    done = subprocess.run([sys.executable, "-m", "services.sources", *argv], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and out.is_file(), done.stderr
    assert "nothing arrived on nobody/robot/camera/rgbd, nobody/robot/detections" in done.stderr, done.stderr
    assert f"on the router tcp/127.0.0.1:{port} and namespace nobody?" in done.stderr, done.stderr


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux /proc, where no file can be created")
def test_record_into_a_folder_it_cannot_write_names_that_folder(tmp_path):
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = dispatch("python -m services.sources", COMMANDS, None, ["record", "--out", "/proc/run.mcap", "--duration", "1"])
    assert code == 2 and "--out: cannot write in /proc (" in err.getvalue() and ".partial-" not in err.getvalue(), err.getvalue()


def test_a_file_of_which_nothing_pairs_is_an_error_that_says_which_option_helps(tmp_path):
    rosbag = tmp_path / "robot_bag"
    realsense_bag(rosbag, n=4)  # colour stamps 2 ms after depth
    mount = ("--height-m", "1.1", "--pitch-deg", "5", "--wait-subscriber", "0", "--connect", "tcp/127.0.0.1:9")
    code, err = run_bag(str(rosbag), *mount, "--max-gap-ms", "1")
    assert code == 2 and err.count("\n") == 1, err
    assert f"{rosbag}: no frame could be played: no depth image on {REALSENSE[1]} had a colour image on {REALSENSE[0]}" in err
    assert "within --max-gap-ms 1 (4 depth and 3 colour images unpaired)" in err and "--no-colour" in err, err
    # the camera info topic is there but holds nothing
    from rosbags.rosbag2 import Writer

    no_info = tmp_path / "no_info"
    with Writer(no_info, version=9) as writer:
        depth_c = writer.add_connection(REALSENSE[1], "sensor_msgs/msg/Image", typestore=typestore())
        writer.add_connection(REALSENSE[2], "sensor_msgs/msg/CameraInfo", typestore=typestore())
        for i in range(2):
            t = T0 + i * 33_333_333
            writer.write(depth_c, t, serialize(array_to_image(np.full((48, 64), 900, np.uint16), "16UC1", t, "cam")))
    code, err = run_bag(str(no_info), *mount, "--no-colour")
    assert code == 2 and f"{REALSENSE[2]} (--info-topic) holds no camera info message" in err, err
