"""Round trips and rejections of every wire payload (common/messages)."""

import msgpack
import numpy as np
import pytest

from common.detection import Detection
from common.messages import MessageError, camera_frame, detections, groups, people, service_info
from common.messages.camera_frame import CameraFrame, FrameTruth
from common.messages.detections import Detections
from common.messages.groups import GroupEntry, GroupModel, Groups
from common.messages.people import People, PersonEntry
from common.messages.service_info import ServiceInfo
from common.messages.trace import Stage

CAMERA = {"fx": 525.0, "fy": 525.0, "cx": 31.5, "cy": 23.5, "width": 64, "height": 48, "height_m": 1.2, "pitch_rad": 0.1}
STAGE = Stage("detector", "depth-v1", "ab" * 32, "12@host:5", 100, 200)


def make_frame(rgb=True, truth=True) -> CameraFrame:
    rng = np.random.default_rng(0)
    depth = rng.integers(0, 8000, size=(48, 64), dtype=np.uint16)
    image = np.zeros((48, 64, 3), np.uint8)
    image[:, :32] = (200, 30, 10)
    t = (
        FrameTruth(
            boxes={"a": (1.0, 2.0, 10.0, 40.0)}, groups=(("a", "b"),), people=({"id": "a", "x": 2.0, "y": 0.5, "theta": 1.0},)
        )
        if truth
        else None
    )
    return CameraFrame("r1", 7, 123456789, dict(CAMERA), depth, image if rgb else None, "demo", t)


def test_camera_frame_round_trip_raw_png_and_jpeg():
    f = make_frame()
    for depth_format in ("raw", "png"):
        back = camera_frame.decode(camera_frame.encode(f, rgb_format="jpeg", depth_format=depth_format))
        assert np.array_equal(back.depth_mm, f.depth_mm)  # depth is lossless in both formats
        assert back.seq == 7 and back.stamp_ns == 123456789 and back.robot == "r1"
        assert back.camera["width"] == 64 and back.camera["fx"] == 525.0
        assert back.rgb.shape == (48, 64, 3)
        # JPEG is lossy but keeps colour order: the left half stays red-ish
        assert abs(int(back.rgb[10, 5, 0]) - 200) < 20 and back.rgb[10, 5, 2] < 40
        assert back.truth.boxes == {"a": (1.0, 2.0, 10.0, 40.0)} and back.truth.groups == (("a", "b"),)
    raw = camera_frame.decode(camera_frame.encode(f, rgb_format="raw"))
    assert np.array_equal(raw.rgb, f.rgb)
    assert camera_frame.decode(camera_frame.encode(f), with_rgb=False).rgb is None


def test_camera_frame_without_rgb_or_truth():
    back = camera_frame.decode(camera_frame.encode(make_frame(rgb=False, truth=False)))
    assert back.rgb is None and back.truth is None


def test_camera_frame_encoder_refuses_lossy_depth_and_mismatched_sizes():
    with pytest.raises(MessageError, match="depth_format"):
        camera_frame.encode(make_frame(), depth_format="jpeg")
    f = make_frame()
    bad = CameraFrame(f.robot, f.seq, f.stamp_ns, {**CAMERA, "width": 640}, f.depth_mm, f.rgb)
    with pytest.raises(MessageError, match="camera says"):
        camera_frame.encode(bad)


def _mutate(data: bytes, path: list, value) -> bytes:
    obj = msgpack.unpackb(data, raw=False)
    target = obj
    for p in path[:-1]:
        target = target[p]
    if value is KeyError:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return msgpack.packb(obj, use_bin_type=True)


@pytest.mark.parametrize(
    ("path", "value", "match"),
    [
        (["schema"], "growl.people", "expected schema"),
        (["v"], 2, "unsupported version 2"),
        (["seq"], -1, r"seq: must be >= 0"),
        (["seq"], "7", r"seq: must be an integer"),
        (["depth", "data"], b"\x00" * 10, "need 6144"),
        (["depth", "dtype"], "<f8", "not allowed"),
        (["depth", "format"], "jpeg", r"expected <u2|could not be decoded"),
        (["camera", "fx"], float("nan"), r"camera.fx: must be finite"),
        (["camera"], KeyError, "missing field 'camera'"),
        (["truth", "boxes", "a"], [5, 5, 1, 1], "out of order"),
        (["rgb", "data"], b"not a jpeg", "could not be decoded"),
    ],
)
def test_camera_frame_decoder_names_the_bad_field(path, value, match):
    data = _mutate(camera_frame.encode(make_frame(), depth_format="raw"), path, value)
    with pytest.raises(MessageError, match=match):
        camera_frame.decode(data)


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (b"", "empty payload"),
        (b"\xc1garbage", "not a msgpack payload"),
        (msgpack.packb([1, 2, 3]), "must be a msgpack map"),
    ],
)
def test_non_payloads_are_rejected(data, match):
    for module in (camera_frame, detections, people, groups, service_info):
        with pytest.raises(MessageError, match=match):
            module.decode(data)


def test_truncated_payloads_never_decode():
    data = camera_frame.encode(make_frame(), depth_format="png")
    for cut in (1, 10, len(data) // 2, len(data) - 1):
        with pytest.raises(MessageError):
            camera_frame.decode(data[:cut])


def test_detections_round_trip_and_validation():
    msg = Detections("r1", 3, 99, dict(CAMERA), (Detection((1, 2, 3, 4), 0.9), Detection((0, 0, 5, 5), 0.4)), (STAGE,))
    back = detections.decode(detections.encode(msg))
    assert back == Detections(
        "r1", 3, 99, back.camera, (Detection((1.0, 2.0, 3.0, 4.0), 0.9), Detection((0.0, 0.0, 5.0, 5.0), 0.4)), (STAGE,)
    )
    with pytest.raises(MessageError, match=r"detections\[0\].box: a box needs 4"):
        detections.decode(_mutate(detections.encode(msg), ["detections", 0, "box"], [1, 2, 3]))
    with pytest.raises(MessageError, match=r"trace\[0\]: missing field 'sha256'"):
        detections.decode(_mutate(detections.encode(msg), ["trace", 0, "sha256"], KeyError))


def test_people_round_trip_to_frame_and_duplicate_ids():
    msg = People(
        "r1",
        4,
        5,
        (PersonEntry("p0", 1.0, 2.0, 0.5, Detection((1, 2, 3, 4), 0.8), 2.2), PersonEntry("p1", 1.5, 2.0, -0.5)),
        frame_id="robot",
        source="orientation",
        trace=(STAGE,),
    )
    back = people.decode(people.encode(msg))
    assert back == msg
    frame = back.to_frame()
    assert frame.ids == ["p0", "p1"] and frame.people[0].theta == 0.5
    with pytest.raises(MessageError, match="duplicate person id 'p0'"):
        people.decode(_mutate(people.encode(msg), ["people", 1, "id"], "p0"))


def test_a_person_carries_its_detection_whole_or_none():
    msg = People(
        "r1", 4, 5, (PersonEntry("p0", 1.0, 2.0, 0.5, Detection((1, 2, 3, 4), 0.8), 2.2), PersonEntry("p1", 1.5, 2.0, -0.5))
    )
    back = people.decode(people.encode(msg))
    assert back.people[0].detection == Detection((1.0, 2.0, 3.0, 4.0), 0.8)
    assert back.people[0].box == (1.0, 2.0, 3.0, 4.0) and back.people[0].score == 0.8
    assert back.people[1].detection is None and back.people[1].box is None and back.people[1].score is None
    with pytest.raises(MessageError, match=r"people\[0\].score: nil while box is given"):
        people.decode(_mutate(people.encode(msg), ["people", 0, "score"], None))
    with pytest.raises(MessageError, match=r"people\[1\].box: nil while score is given"):
        people.decode(_mutate(people.encode(msg), ["people", 1, "score"], 0.5))


def make_groups() -> Groups:
    ppl = (PersonEntry("a", 0, 0, 0), PersonEntry("b", 1, 0, 3.1), PersonEntry("c", 5, 5, 0))
    matrix = np.array([[0, 0.9, 0.1], [0.9, 0, 0.2], [0.1, 0.2, 0]], np.float32)
    return Groups(
        "r1",
        9,
        10,
        ppl,
        (GroupEntry(0, ("a", "b"), 0.9, (0.5, 0.0)),),
        GroupModel("growl", "growl-v1", "cd" * 32),
        12.5,
        "robot",
        ("a", "b", "c"),
        matrix,
        (STAGE,),
    )


def test_groups_round_trip():
    msg = make_groups()
    back = groups.decode(groups.encode(msg))
    assert back.member_groups() == (("a", "b"),)
    assert np.array_equal(back.pair_probabilities, msg.pair_probabilities) and back.pair_ids == ("a", "b", "c")
    assert back.model == msg.model and back.latency_ms == 12.5 and back.people == msg.people


@pytest.mark.parametrize(
    ("path", "value", "match"),
    [
        (["groups", 0, "members"], ["a"], "at least 2 members"),
        (["groups", 0, "members"], ["a", "zz"], "'zz' is not in people"),
        (["groups", 0, "confidence"], 1.5, r"must be in \[0, 1\]"),
        (["pair_probabilities", "ids"], ["a", "b"], "does not match 2 ids"),
        (["model", "sha256"], KeyError, "missing field 'sha256'"),
        (["pair_probabilities", "matrix", "data"], b"\x00\x00\xc0\x7f" * 9, r"finite and in \[0, 1\]"),
    ],
)
def test_groups_decoder_checks_consistency(path, value, match):
    with pytest.raises(MessageError, match=match):
        groups.decode(_mutate(groups.encode(make_groups()), path, value))


def test_service_info_round_trip_and_validation():
    info = ServiceInfo(
        "detector",
        "r1",
        "growl",
        "1@h:2",
        1,
        "h",
        2,
        3,
        {"id": "depth", "sha256": "", "backend": "depth"},
        {"python": "3.11"},
        {"received": 5, "processed": 4, "published": 4, "dropped": 1, "rejected": 0, "unmatched": 0},
        "ok",
        None,
        {"rate": 10.0},
    )
    assert service_info.decode(service_info.encode(info)) == info
    with pytest.raises(MessageError, match=r"model.extra: must be a string, number"):
        service_info.decode(_mutate(service_info.encode(info), ["model", "extra"], [1, 2]))
    with pytest.raises(MessageError, match=r"counters: missing field 'rejected'"):
        service_info.decode(_mutate(service_info.encode(info), ["counters", "rejected"], KeyError))
