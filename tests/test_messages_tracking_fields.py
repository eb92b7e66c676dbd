"""The additive fields of tracking: ``odom`` on camera frames and detections, ``track`` on people."""

from __future__ import annotations

import msgpack
import numpy as np
import pytest

from common.camera import DEFAULT_CAMERA
from common.detection import Detection
from common.messages import MessageError, camera_frame, detections, people
from common.messages.camera_frame import CameraFrame, OdomPose
from common.messages.detections import Detections
from common.messages.people import People, PersonEntry, TrackInfo

STAMP = 1_700_000_000_000_000_000


def _frame(odom: OdomPose | None) -> CameraFrame:
    depth = np.zeros((DEFAULT_CAMERA.height, DEFAULT_CAMERA.width), np.uint16)
    return CameraFrame("r1", 3, STAMP, DEFAULT_CAMERA.to_dict(), depth, None, "test", None, odom)


def _edit(data: bytes, key: str, value) -> bytes:
    obj = msgpack.unpackb(data, raw=False)
    obj[key] = value
    return msgpack.packb(obj, use_bin_type=True)


def test_odom_round_trips_and_is_optional_on_camera_frames_and_detections():
    pose = OdomPose(1.5, -2.0, 0.3, "odom")
    assert camera_frame.decode(camera_frame.encode(_frame(pose))).odom == pose
    plain = camera_frame.encode(_frame(None))
    assert "odom" not in msgpack.unpackb(plain, raw=False) and camera_frame.decode(plain).odom is None
    assert camera_frame.decode(_edit(plain, "odom", None)).odom is None
    dets = Detections("r1", 3, STAMP, DEFAULT_CAMERA.to_dict(), (Detection((1, 2, 30, 90), 0.9),), (), pose)
    assert detections.decode(detections.encode(dets)).odom == pose
    assert detections.decode(detections.encode(Detections("r1", 3, STAMP, DEFAULT_CAMERA.to_dict(), ()))).odom is None


@pytest.mark.parametrize(
    ("value", "match"),
    [
        ({"x": 1.0, "y": 2.0, "yaw": float("nan"), "frame_id": "odom"}, r"odom\.yaw: must be finite"),
        ({"x": 1.0, "y": 2.0, "frame_id": "odom"}, r"odom: missing field 'yaw'"),
        ({"x": 1.0, "y": 2.0, "yaw": 0.0, "frame_id": ""}, r"odom\.frame_id: must be a non-empty"),
        ({"x": 1.0, "y": 2.0, "yaw": 0.0}, r"odom: missing field 'frame_id'"),
        ([1.0, 2.0, 0.0], r"odom: must be a map"),
    ],
)
def test_a_bad_odom_pose_is_rejected_naming_the_field(value, match):
    data = _edit(camera_frame.encode(_frame(None)), "odom", value)
    with pytest.raises(MessageError, match=match):
        camera_frame.decode(data)
    dets = detections.encode(Detections("r1", 3, STAMP, DEFAULT_CAMERA.to_dict(), ()))
    with pytest.raises(MessageError, match=match):
        detections.decode(_edit(dets, "odom", value))


def test_track_map_round_trips_and_bad_ones_are_rejected():
    person = PersonEntry("t7", 1.0, 2.0, 0.5, Detection((1, 2, 3, 4), 0.8), 2.2, TrackInfo(1.25, 13, 0.4, -0.1))
    msg = People("r1", 4, STAMP, (person, PersonEntry("ext", 3.0, 1.0, 0.0)), frame_id="odom", source="orientation")
    back = people.decode(people.encode(msg))
    assert back == msg and back.people[1].track is None and back.frame_id == "odom"
    wire = msgpack.unpackb(people.encode(msg), raw=False)
    assert wire["people"][0]["track"] == {"age_s": 1.25, "hits": 13, "velocity": [0.4, -0.1]}
    assert "track" not in wire["people"][1]
    for bad, match in (
        ({"age_s": -1.0, "hits": 2, "velocity": [0.0, 0.0]}, r"people\[0\]\.track\.age_s: must be >= 0"),
        ({"age_s": 1.0, "hits": 0, "velocity": [0.0, 0.0]}, r"people\[0\]\.track\.hits: must be >= 1"),
        ({"age_s": 1.0, "hits": 2, "velocity": [0.0]}, r"people\[0\]\.track\.velocity: must be \[vx, vy\]"),
        ({"age_s": 1.0, "hits": 2, "velocity": [0.0, float("inf")]}, r"velocity\[1\]: must be finite"),
    ):
        wire["people"][0]["track"] = bad
        with pytest.raises(MessageError, match=match):
            people.decode(msgpack.packb(wire, use_bin_type=True))


def test_an_external_trackers_duplicate_id_is_rejected_naming_it():
    msg = People("r1", 4, STAMP, (PersonEntry("a", 1.0, 2.0, 0.5), PersonEntry("a", 3.0, 1.0, 0.0)), frame_id="salsa_ps")
    with pytest.raises(MessageError, match=r"people\[1\]\.id: duplicate person id 'a' \(ids must be unique within a payload\)"):
        people.decode(people.encode(msg))
