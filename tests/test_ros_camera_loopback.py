"""The ros-camera process on Zenoh: a router and ``python -m services.sources ros-camera`` on a free
loopback port with a private namespace. The test publishes CDR ``Image``/``CameraInfo`` samples on
the topic keys (as zenoh-bridge-ros2dds would, with the ``application/cdr;<type>`` encoding) and
receives ``growl.camera_frame`` payloads whose depth is exactly what was sent. A frame before any camera
info and a depth image without its colour are counted, not published; samples of the wrong
type and garbage in between are counted in the service's stats and do not stop later frames.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import pytest

from common.health import service_infos
from common.messages import camera_frame, service_info
from common.messages.service_info import ServiceInfo
from common.ros.images import array_to_image, camera_info
from common.ros.types import cdr_encoding, serialize
from common.runtime.inbox import Inbox
from common.runtime.local_pipeline import LocalPipeline, ServiceFailed
from services.sources.pacing import wait_for_subscriber

H, W = 120, 160
CAMERA = {"fx": 130.0, "fy": 130.0, "cx": 79.5, "cy": 59.5, "width": W, "height": H}
PERIOD_NS = 33_000_000
IMAGE, INFO = "sensor_msgs/msg/Image", "sensor_msgs/msg/CameraInfo"


def depth_of(k: int) -> np.ndarray:
    rng = np.random.default_rng(k + 1)
    return rng.integers(400, 8000, size=(H, W)).astype(np.uint16)


def colour_of(k: int) -> np.ndarray:
    out = np.zeros((H, W, 3), np.uint8)
    out[:, :, k % 3] = 180  # k = -1 lights channel 2
    return out


@pytest.fixture(scope="module")
def ros_camera(tmp_path_factory: pytest.TempPathFactory):
    lp = LocalPipeline(Path(tmp_path_factory.mktemp("ros-camera")), prefix="rc")
    topics = {name: f"{lp.keys.namespace}/bridge/camera/{name}" for name in ("depth", "color", "info")}
    try:
        lp.start_router()
        lp.start(
            "ros-camera",
            *("-m", "services.sources", "ros-camera", "--camera-height", "1.3", "--pitch-deg", "10"),
            *("--depth-topic", topics["depth"], "--colour-topic", "/" + topics["color"], "--info-topic", topics["info"]),
        )
        try:
            lp.wait_services({"ros-camera"}, 60)
        except ServiceFailed as exc:
            pytest.fail(str(exc))
        yield lp, topics
    finally:
        lp.stop_all()


def stats_of(lp: LocalPipeline, timeout_s: float = 10.0) -> ServiceInfo:
    info = service_infos(lp.session, lp.keys, timeout_s=timeout_s).get("ros-camera")
    assert isinstance(info, ServiceInfo), f"no info from ros-camera: {info}\n{lp.log_text('ros-camera')}"
    return info


def wait_for_counter(lp: LocalPipeline, name: str, value: int, timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    while (counters := stats_of(lp).counters).get(name) != value:
        assert time.monotonic() < deadline, f"{name} never reached {value}: {counters}\n{lp.log_text('ros-camera')}"
        time.sleep(0.05)


def test_cdr_topics_become_camera_frames_and_bad_samples_stop_nothing(ros_camera) -> None:
    import zenoh

    lp, topics = ros_camera
    session = lp.session
    inbox = Inbox()
    sub = session.declare_subscriber(lp.keys.camera_frame, inbox.add(lp.keys.camera_frame, 64))
    stats: list[ServiceInfo] = []
    stats_sub = session.declare_subscriber(
        lp.keys.stats("ros-camera"), lambda s: stats.append(service_info.decode(s.payload.to_bytes()))
    )
    pubs = {
        name: session.declare_publisher(
            key,
            encoding=zenoh.Encoding(cdr_encoding(INFO if name == "info" else IMAGE)),
            reliability=zenoh.Reliability.RELIABLE,
            # a put's default is to drop a sample its transmission queue has no room for: a 0.9 MB image
            # was lost that way (reproducibly after tests/test_ros_camera_bench.py in the same process)
            congestion_control=zenoh.CongestionControl.BLOCK,
        )
        for name, key in topics.items()
    }
    stop = threading.Event()
    for pub in pubs.values():
        assert wait_for_subscriber(pub, 10, stop), f"ros-camera did not subscribe its topics\n{lp.log_text('ros-camera')}"
    t0 = time.time_ns() - 10 * PERIOD_NS
    sent: dict[int, np.ndarray] = {}
    for k in range(-1, 7):  # -1: before any camera info; 4: depth without its colour image
        stamp = t0 + k * PERIOD_NS
        if k == 0:
            pubs["info"].put(serialize(camera_info({**CAMERA, "height_m": 1.0, "pitch_rad": 0.0}, t0, "cam_optical")))
        if k != 4:
            pubs["color"].put(serialize(array_to_image(colour_of(k), "bgr8", stamp, "cam_optical")))
        pubs["depth"].put(serialize(array_to_image(depth_of(k), "16UC1", stamp, "cam_optical")))
        if k not in (-1, 4):
            sent[stamp] = depth_of(k)
        if k == -1:  # the info must come after this frame has been taken (the queues do not order across keys)
            wait_for_counter(lp, "waiting_for_info", 1)
        if k == 2:  # between two good frames: a CameraInfo on the depth key (its own encoding says so), and garbage
            pubs["depth"].put(
                serialize(camera_info({**CAMERA, "height_m": 1.0, "pitch_rad": 0.0}, stamp, "x")), encoding=cdr_encoding(INFO)
            )
            pubs["depth"].put(b"\x00\x01\x00\x00 not an image", encoding=zenoh.Encoding("application/cdr"))
        time.sleep(0.03)
    frames: list[camera_frame.CameraFrame] = []
    deadline = time.monotonic() + 20
    while len(frames) < len(sent) and time.monotonic() < deadline:
        frames += [camera_frame.decode(item.data) for item in inbox.wait(0.2)]
    sub.undeclare()
    assert [f.stamp_ns for f in frames] == sorted(sent), f"frames {[f.stamp_ns for f in frames]}\n{lp.log_text('ros-camera')}"
    assert [f.seq for f in frames] == list(range(len(sent)))
    for f in frames:
        np.testing.assert_array_equal(f.depth_mm, sent[f.stamp_ns])
        k = (f.stamp_ns - t0) // PERIOD_NS
        assert f.rgb is not None and f.rgb.shape == (H, W, 3) and f.robot == lp.keys.robot
        lit = 2 - k % 3  # the bgr8 channel k % 3, in RGB order (JPEG keeps a flat colour within a few levels)
        assert f.rgb[H // 2, W // 2, lit] > 150 and np.delete(f.rgb[H // 2, W // 2], lit).max() < 40, f.rgb[H // 2, W // 2]
        assert f.camera["height_m"] == 1.3 and abs(f.camera["pitch_rad"] - np.radians(10)) < 1e-12
        assert f.camera["fx"] == CAMERA["fx"] and f.camera["width"] == W
    info = stats_of(lp)
    assert info.counters["paired"] == len(sent) and info.counters["published"] == len(sent)
    assert info.counters["wrong_type"] == 1 and info.counters["bad_sample"] == 1 and info.counters["rejected"] == 2
    assert info.counters["waiting_for_info"] == 1 and info.counters["unpaired_depth"] == 1
    assert info.counters["unmatched"] == 2 and info.counters["unpaired_colour"] == 0
    assert info.last_rejection is not None and topics["depth"] in info.last_rejection
    deadline = time.monotonic() + 5  # the once-a-second stats carry the own counters too
    while not any(s.counters.get("paired") == len(sent) for s in stats) and time.monotonic() < deadline:
        time.sleep(0.1)
    stats_sub.undeclare()
    assert any(s.counters.get("wrong_type") == 1 for s in stats), [s.counters for s in stats[-2:]]
    log = lp.log_text("ros-camera", tail=20_000)
    assert "the sample is sensor_msgs/msg/CameraInfo" in log and topics["depth"] in log  # the warning names key and type
    assert f"came before any camera info on {topics['info']}" in log
    for pub in pubs.values():
        pub.undeclare()


def test_stops_cleanly_on_sigterm(ros_camera) -> None:
    lp, _ = ros_camera
    assert lp.stop("ros-camera") == 0, lp.log_text("ros-camera")
