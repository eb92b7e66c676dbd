"""The live view's parts without a browser or Zenoh: the camera image kept as JPEG, the event map of a
groups payload, the bounded state, the feed's handling of bad payloads, and the HTTP server's routes
and event stream on a free loopback port (``tests/test_live_view_browser.py`` runs it all in Chromium)."""

from __future__ import annotations

import base64
import json
import threading
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from typing import Any

import cv2
import msgpack
import numpy as np
import pytest

from common.camera import DEFAULT_CAMERA
from common.detection import Detection
from common.group_colours import group_colour
from common.messages import MessageError, camera_frame, groups
from common.messages.groups import GroupEntry, GroupModel, Groups
from common.messages.people import PersonEntry
from common.runtime.inbox import Item
from services.grouper.live_view.camera_image import CameraImage, camera_image
from services.grouper.live_view.feed import ViewFeed
from services.grouper.live_view.server import ViewServer
from services.grouper.live_view.view_event import view_event
from services.grouper.live_view.view_state import ViewState

W, H = DEFAULT_CAMERA.width, DEFAULT_CAMERA.height


def frame_payload(seq: int = 3, rgb_format: str = "jpeg", robot: str = "r1", with_rgb: bool = True) -> bytes:
    rng = np.random.default_rng(seq)
    rgb = rng.integers(0, 255, (H, W, 3), dtype=np.uint8) if with_rgb else None
    msg = camera_frame.CameraFrame(robot, seq, 1_000 + seq, DEFAULT_CAMERA.to_dict(), np.full((H, W), 2000, np.uint16), rgb)
    return camera_frame.encode(msg, rgb_format=rgb_format)


def make_groups(seq: int = 3, robot: str = "r1", frame_id: str = "robot") -> Groups:
    people = (
        PersonEntry("a", 2.0, 0.3, 3.0, Detection((100, 100, 200, 400), 0.9)),
        PersonEntry("b", 2.2, -0.4, 1.5, Detection((300, 110, 380, 400), 0.8)),
        PersonEntry("c", 3.0, 1.0, 0.0),
        PersonEntry("d", 4.0, 0.0, 3.1),
        PersonEntry("e", 4.2, 0.6, -1.0),
    )
    return Groups(
        robot,
        seq,
        1_000 + seq,
        people,
        (GroupEntry("g7", ("a", "b"), 0.9, (2.1, -0.05), 3, 1.5),),
        GroupModel("growl", "growl-v1", "cd" * 32),
        42.0,
        frame_id,
        tentative=(GroupEntry("g9", ("d", "e"), None, (4.1, 0.3), 5, 0.2),),
    )


# -- the camera image ------------------------------------------------------------------------------
def test_jpeg_colour_is_kept_byte_for_byte() -> None:
    data = frame_payload(rgb_format="jpeg")
    sent = msgpack.unpackb(data, raw=False)["rgb"]["data"]
    image = camera_image(data)
    assert image.jpeg == sent and not image.reencoded
    assert (image.robot, image.seq, image.stamp_ns) == ("r1", 3, 1003)
    assert image.camera["fx"] == DEFAULT_CAMERA.fx and image.camera["width"] == W


def test_raw_colour_is_encoded_once_as_jpeg() -> None:
    image = camera_image(frame_payload(rgb_format="raw"))
    assert image.reencoded and image.jpeg is not None
    decoded = cv2.imdecode(np.frombuffer(image.jpeg, np.uint8), cv2.IMREAD_COLOR)
    assert decoded.shape == (H, W, 3)


def test_frame_without_colour_has_no_image() -> None:
    assert camera_image(frame_payload(with_rgb=False)).jpeg is None


def _mutated(data: bytes, path: list[Any], value: Any) -> bytes:
    obj = msgpack.unpackb(data, raw=False)
    target = obj
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    return msgpack.packb(obj, use_bin_type=True)


@pytest.mark.parametrize(
    ("path", "value", "match"),
    [
        (["schema"], "growl.people", "schema"),
        (["rgb", "data"], b"not a jpeg", r"rgb.data: could not be decoded: not a JPEG"),
        (["rgb", "shape"], [10, 10, 3], r"rgb.shape: \[10, 10, 3\] does not match"),
        (["camera", "fx"], "wide", r"camera.fx"),
        (["seq"], -1, r"\.seq"),
    ],
)
def test_bad_camera_payload_names_the_field(path: list[Any], value: Any, match: str) -> None:
    with pytest.raises(MessageError, match=match):
        camera_image(_mutated(frame_payload(), path, value))


def test_jpeg_of_another_size_than_the_camera_is_refused() -> None:
    _, small = cv2.imencode(".jpg", np.zeros((20, 30, 3), np.uint8))
    data = _mutated(frame_payload(), ["rgb", "data"], small.tobytes())
    with pytest.raises(MessageError, match="the jpeg header says 30x20"):
        camera_image(data)


# -- the event map ---------------------------------------------------------------------------------
def test_event_carries_people_groups_and_colours() -> None:
    image = camera_image(frame_payload())
    ev = view_event(make_groups(), image, received_ns=5, image_mode="url")
    assert (ev["seq"], ev["robot"], ev["frame_id"], ev["latency_ms"], ev["received_ns"]) == (3, "r1", "robot", 42.0, 5)
    assert [g["id"] for g in ev["groups"]] == ["g7"] and [g["id"] for g in ev["tentative"]] == ["g9"]
    by_id = {p["id"]: p for p in ev["people"]}
    assert by_id["a"]["group"] == by_id["b"]["group"] == "g7" and by_id["d"]["group"] == "g9" and by_id["c"]["group"] is None
    assert by_id["a"]["colour"] == ev["groups"][0]["colour"] == "#{:02x}{:02x}{:02x}".format(*group_colour("g7"))
    assert by_id["c"]["colour"] == "#969696"
    assert by_id["a"]["box"] == [100.0, 100.0, 200.0, 400.0] and by_id["c"]["box"] is None
    assert ev["camera"] == DEFAULT_CAMERA.to_dict()
    assert ev["image"] == {"seq": 3, "url": "/frame/r1/3.jpg"}
    json.dumps(ev)  # the page receives it as JSON


def test_facing_arrow_is_projected_onto_the_image() -> None:
    ev = view_event(make_groups(), camera_image(frame_payload()), 0)
    a = next(p for p in ev["people"] if p["id"] == "a")
    (u0, v0), (u1, v1) = a["arrow_px"]
    want = DEFAULT_CAMERA.project(np.array([[2.0, 0.3, 0.0], [2.0 + 0.6 * np.cos(3.0), 0.3 + 0.6 * np.sin(3.0), 0.0]]))
    assert np.allclose([[u0, v0], [u1, v1]], want)
    behind = Groups("r1", 3, 1003, (PersonEntry("z", -2.0, 0.0, 0.0),), (), GroupModel("m", "m", "m"), 1.0)
    assert view_event(behind, camera_image(frame_payload()), 0)["people"][0]["arrow_px"] is None


def test_no_arrows_without_a_camera_or_outside_the_robot_frame() -> None:
    assert all(p["arrow_px"] is None for p in view_event(make_groups(), None, 0)["people"])
    odom = view_event(make_groups(frame_id="odom"), camera_image(frame_payload()), 0)
    assert all(p["arrow_px"] is None for p in odom["people"]) and odom["camera"] is not None


def test_inline_image_is_the_jpeg_in_base64() -> None:
    image = camera_image(frame_payload())
    ev = view_event(make_groups(), image, 0, image_mode="inline")
    assert ev["image"]["seq"] == 3 and base64.b64decode(ev["image"]["jpeg_b64"]) == image.jpeg
    with pytest.raises(ValueError, match="image mode"):
        view_event(make_groups(), image, 0, image_mode="png")


# -- the state ---------------------------------------------------------------------------------------
def _image(seq: int, robot: str = "r1") -> CameraImage:
    return CameraImage(robot, seq, seq, DEFAULT_CAMERA.to_dict(), b"\xff\xd8jpeg")


def test_state_pairs_groups_with_the_image_of_their_seq() -> None:
    state = ViewState(images_kept=4)
    for seq in range(10):
        state.add_image(_image(seq))
    state.add_groups(make_groups(seq=8), 1)
    view = state.wait_newer("r1", 0, 0.0)
    assert view is not None and view.image is not None and view.image.seq == 8
    assert state.image("r1", 5) is None and state.image("r1", 6) is not None  # only the last 4 kept
    state.add_groups(make_groups(seq=2), 2)  # its frame is gone: drawn without the image, counted
    view = state.wait_newer("r1", view.version, 0.0)
    assert view is not None and view.image is None
    assert state.status("r1", 2.0)["unpaired"] == 1


def test_state_forgets_the_robot_heard_from_longest_ago() -> None:
    state = ViewState(max_robots=3)
    for robot in ("a", "b", "c", "d"):
        state.add_groups(make_groups(robot=robot), 0)
    assert state.robots() == ["b", "c", "d"]


def test_wait_newer_wakes_when_a_payload_arrives() -> None:
    state = ViewState()
    got: list[Any] = []
    waiter = threading.Thread(target=lambda: got.append(state.wait_newer("r1", 0, 5.0)))
    waiter.start()
    time.sleep(0.05)
    t0 = time.monotonic()
    state.add_groups(make_groups(), 0)
    waiter.join(5)
    assert got and got[0] is not None and got[0].groups.seq == 3
    assert time.monotonic() - t0 < 1.0
    assert state.wait_newer("r1", got[0].version, 0.05) is None  # nothing newer
    assert state.wait_newer("other", 0, 0.0) is None


def test_status_counts_bad_payloads_and_ages() -> None:
    state = ViewState()
    st = state.status("r1", 2.0)
    assert st["groups_age_s"] is None and st["camera_age_s"] is None and st["robots"] == []
    state.count_bad("camera", "camera: broken")
    state.add_groups(make_groups(), 0)
    st = state.status("r1", 2.0)
    assert st["bad_payloads"] == {"groups": 0, "camera": 1} and st["last_error"] == "camera: broken"
    assert st["groups_age_s"] is not None and st["groups_age_s"] < 1 and st["groups_received"] == 1
    assert st["robots"] == ["r1"] and st["stale_s"] == 2.0


# -- the feed (a stand-in session: the subscriptions are not exercised here) --------------------------
class _Sub:
    def __init__(self, key: str) -> None:
        self.key = key
        self.undeclared = False

    def undeclare(self) -> None:
        self.undeclared = True


class _Session:
    def __init__(self) -> None:
        self.subs: list[_Sub] = []

    def declare_subscriber(self, key: str, callback: Any) -> _Sub:
        self.subs.append(_Sub(key))
        return self.subs[-1]


def test_feed_counts_bad_payloads_and_keeps_the_good_ones() -> None:
    state = ViewState()
    feed = ViewFeed(_Session(), "ns", state)
    try:
        feed.handle(Item("camera", frame_payload(seq=3), 1))
        feed.handle(Item("camera", b"\x00garbage", 2))
        feed.handle(Item("groups", b"\x93\x01\x02", 3))
        feed.handle(Item("groups", groups.encode(make_groups(seq=3)), 4))
        st = state.status("r1", 2.0)
        assert st["bad_payloads"] == {"groups": 1, "camera": 1}
        assert st["groups_received"] == 1 and st["images_received"] == 1
        view = state.wait_newer("r1", 0, 0.0)
        assert view is not None and view.image is not None and view.image.seq == 3 and view.received_ns == 4
    finally:
        feed.close()


def test_feed_subscribes_to_a_bounded_number_of_cameras() -> None:
    session = _Session()
    feed = ViewFeed(session, "ns", ViewState())
    try:
        assert [s.key for s in session.subs] == ["groups/*"]
        for robot in ("a", "b", "a", "c", "d", "e"):
            feed.want_camera(robot)
        cameras = [s for s in session.subs if s.key != "groups/*"]
        assert [s.key for s in cameras] == [f"ns/{r}/camera/rgbd" for r in "abcde"]
        assert [s.key for s in cameras if s.undeclared] == ["ns/b/camera/rgbd"]  # a was asked for again
        with pytest.raises(ValueError, match="robot id"):
            feed.want_camera("no/slash")
    finally:
        feed.close()


# -- the server ------------------------------------------------------------------------------------
@pytest.fixture
def server() -> Iterator[ViewServer]:
    state = ViewState()
    asked: list[str] = []
    srv = ViewServer(("127.0.0.1", 0), state, "r1", stale_s=2.0, want_camera=asked.append)
    srv.asked = asked  # type: ignore[attr-defined]
    thread = threading.Thread(target=srv.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
    thread.start()
    try:
        yield srv
    finally:
        state.close()
        srv.shutdown()
        srv.server_close()


def _get(srv: ViewServer, path: str) -> tuple[int, str, bytes]:
    try:
        with urllib.request.urlopen(srv.url.rstrip("/") + path, timeout=5) as resp:
            return resp.status, resp.headers["Content-Type"], resp.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.headers["Content-Type"], exc.read()


def test_server_serves_the_page_and_its_files(server: ViewServer) -> None:
    status, kind, body = _get(server, "/")
    assert status == 200 and kind.startswith("text/html") and b"/static/view.js" in body
    assert b"http://" not in body and b"https://" not in body  # nothing fetched from elsewhere
    for name, kind_prefix in (("view.js", "text/javascript"), ("view.css", "text/css")):
        status, kind, body = _get(server, f"/static/{name}")
        assert status == 200 and kind.startswith(kind_prefix) and body
        assert b"https://" not in body
    for path in ("/static/../server.py", "/static/%2e%2e/server.py", "/static/nothing.js", "/nowhere"):
        assert _get(server, path)[0] == 404, path


def test_server_serves_kept_frames_only(server: ViewServer) -> None:
    server.state.add_image(camera_image(frame_payload(seq=4)))
    status, kind, body = _get(server, "/frame/r1/4.jpg")
    assert status == 200 and kind == "image/jpeg" and body[:2] == b"\xff\xd8"
    assert _get(server, "/frame/r1/5.jpg")[0] == 404
    assert _get(server, "/frame/r1/x.jpg")[0] == 404


def test_status_json_and_bad_robot(server: ViewServer) -> None:
    status, kind, body = _get(server, "/status.json?robot=r1")
    assert status == 200 and kind == "application/json" and json.loads(body)["robot"] == "r1"
    status, _, body = _get(server, "/status.json?robot=a/b")
    assert status == 400 and b"robot id" in body
    assert _get(server, "/events?image=gif")[0] == 400


def _read_events(resp: Any, until: Any, timeout_s: float) -> list[tuple[str, Any]]:
    """Events (name, parsed data) of a stream, up to the first for which ``until(name, data)``."""
    events: list[tuple[str, Any]] = []
    name = ""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        line = resp.readline().decode().rstrip("\n")
        if line.startswith("event: "):
            name = line.removeprefix("event: ")
        elif line.startswith("data: "):
            events.append((name, json.loads(line.removeprefix("data: "))))
            if until(*events[-1]):
                break
    return events


def test_event_stream_sends_status_then_each_payload(server: ViewServer) -> None:
    state = server.state
    with urllib.request.urlopen(server.url + "events?robot=r2&image=inline", timeout=5) as resp:
        assert resp.headers["Content-Type"] == "text/event-stream"
        first = _read_events(resp, lambda name, data: True, 5)
        assert first[0][0] == "status" and first[0][1]["robot"] == "r2" and first[0][1]["groups_age_s"] is None
        assert server.asked == ["r2"]  # type: ignore[attr-defined]
        state.add_image(camera_image(frame_payload(seq=6, robot="r2")))
        state.add_groups(make_groups(seq=6, robot="r2"), 11)
        got = _read_events(resp, lambda name, data: name == "groups", 5)
        assert got[-1][0] == "groups" and got[-1][1]["seq"] == 6 and got[-1][1]["received_ns"] == 11
        assert base64.b64decode(got[-1][1]["image"]["jpeg_b64"]) == state.image("r2", 6).jpeg  # type: ignore[union-attr]
        state.add_groups(make_groups(seq=1, robot="other"), 12)  # another robot's payload is not sent here
        state.add_groups(make_groups(seq=7, robot="r2"), 13)
        got = _read_events(resp, lambda name, data: name == "groups", 5)
        assert [data["seq"] for name, data in got if name == "groups"] == [7]
        assert got[-1][1]["image"] is None  # seq 7 had no camera frame
        later = _read_events(resp, lambda name, data: name == "status", 3)
        assert later[-1][1]["groups_received"] == 2 and later[-1][1]["robots"] == ["other", "r2"]
