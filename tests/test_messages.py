"""Round trips and rejections of every wire payload (common/messages)."""

from dataclasses import replace

import msgpack
import numpy as np
import pytest

from common.detection import Detection
from common.messages import MessageError, camera_frame, codec, detections, groups, people, service_info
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
        (GroupEntry("g7", ("a", "b"), 0.9, (0.5, 0.0), 3, 1.5),),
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
    assert back.groups == msg.groups and back.groups[0].id == "g7" and back.groups[0].age_s == 1.5


def test_groups_v1_payload_is_refused():
    """v2 changed what a group id means: a v1 reader's payload must not be misread, nor v2 by v1 readers."""
    obj = msgpack.unpackb(groups.encode(make_groups()), raw=False)
    obj["v"] = 1
    with pytest.raises(MessageError, match="version"):
        groups.decode(msgpack.packb(obj, use_bin_type=True))


def test_groups_tentative_round_trip_and_disjoint_from_confirmed():
    msg = replace(make_groups(), tentative=(GroupEntry("g8", ("c", "b"), None, (3.0, 2.5), 9, 0.2),))
    with pytest.raises(MessageError, match="'b' is in two groups"):
        groups.decode(groups.encode(msg))
    ok = replace(msg, groups=(), tentative=msg.tentative)
    assert groups.decode(groups.encode(ok)).tentative == ok.tentative


def test_groups_dense_matrix_up_to_the_limit_then_sparse():
    n = groups.MAX_DENSE_PAIR_PEOPLE + 1
    ppl = tuple(PersonEntry(f"p{k}", float(k), 0.0, 0.0) for k in range(n))
    matrix = np.zeros((n, n), np.float32)
    matrix[0, 1] = matrix[1, 0] = 0.8
    matrix[2, 3] = matrix[3, 2] = 0.01  # below the floor: left out
    small = replace(make_groups(), groups=(), people=ppl[:-1], pair_ids=tuple(p.id for p in ppl[:-1]))
    small = replace(small, pair_probabilities=matrix[:-1, :-1])
    back = groups.decode(groups.encode(small))
    assert back.pair_sparse is None and np.array_equal(back.pair_probabilities, matrix[:-1, :-1])
    big = replace(small, people=ppl, pair_ids=tuple(p.id for p in ppl), pair_probabilities=matrix)
    back = groups.decode(groups.encode(big))
    assert back.pair_probabilities is None and back.pair_sparse is not None
    assert back.pair_sparse.i.tolist() == [0] and back.pair_sparse.j.tolist() == [1]
    assert back.pair_sparse.p.tolist() == pytest.approx([0.8])


def test_groups_payload_of_10000_people_stays_small():
    """Issue 15: the pair part of a groups payload is bounded whatever the number of people."""
    n = 10_000
    ids = tuple(f"p{k}" for k in range(n))
    rng = np.random.default_rng(0)
    i = rng.integers(0, n, 300_000)
    j = rng.integers(0, n, 300_000)
    p = rng.uniform(0.0, 1.0, 300_000)
    sparse = groups.SparsePairs.from_triples(i, j, p)
    assert len(sparse) == groups.MAX_SPARSE_PAIRS and float(sparse.p.min()) >= groups.SPARSE_PAIR_FLOOR
    assert float(sparse.p.min()) >= float(np.sort(p[i != j])[-groups.MAX_SPARSE_PAIRS])  # the most probable kept
    msg = replace(make_groups(), people=(), groups=(), pair_ids=ids, pair_probabilities=None, pair_sparse=sparse)
    data = groups.encode(msg)
    pair_bytes = len(data) - len(groups.encode(replace(msg, pair_ids=None, pair_sparse=None)))
    dense_bytes = 4 * n * n
    assert pair_bytes < 12 * groups.MAX_SPARSE_PAIRS + 10 * n + 1024  # triples plus the id list
    assert pair_bytes * 1000 < dense_bytes


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda sp: {**sp, "p": {**sp["p"], "data": b"\x00\x00\xc0\x7f" + sp["p"]["data"][4:]}}, r"finite and in \[0, 1\]"),
        (lambda sp: {**sp, "i": sp["j"], "j": sp["i"]}, "0 <= i < j"),
        (lambda sp: {**sp, "p": {**sp["p"], "shape": [0], "data": b""}}, "same length"),
    ],
)
def test_groups_sparse_pairs_are_checked(mutate, match):
    n = groups.MAX_DENSE_PAIR_PEOPLE + 2
    ppl = tuple(PersonEntry(f"p{k}", float(k), 0.0, 0.0) for k in range(n))
    matrix = np.zeros((n, n), np.float32)
    matrix[0, 1] = matrix[1, 0] = 0.8
    msg = replace(make_groups(), groups=(), people=ppl, pair_ids=tuple(p.id for p in ppl), pair_probabilities=matrix)
    obj = msgpack.unpackb(groups.encode(msg), raw=False)
    obj["pair_probabilities"]["sparse"] = mutate(obj["pair_probabilities"]["sparse"])
    with pytest.raises(MessageError, match=match):
        groups.decode(msgpack.packb(obj, use_bin_type=True))


def test_groups_dense_matrix_above_the_limit_is_refused():
    n = groups.MAX_DENSE_PAIR_PEOPLE + 1
    ppl = tuple(PersonEntry(f"p{k}", float(k), 0.0, 0.0) for k in range(n))
    obj = msgpack.unpackb(groups.encode(replace(make_groups(), groups=(), people=ppl, pair_ids=None, pair_probabilities=None)))
    obj["pair_probabilities"] = {"ids": [p.id for p in ppl], "dense": codec.encode_array(np.zeros((n, n), np.float32))}
    with pytest.raises(MessageError, match=f"{n} ids > limit {n - 1}"):
        groups.decode(msgpack.packb(obj, use_bin_type=True))


@pytest.mark.parametrize(
    ("path", "value", "match"),
    [
        (["groups", 0, "members"], ["a"], "at least 2 members"),
        (["groups", 0, "members"], ["a", "zz"], "'zz' is not in people"),
        (["groups", 0, "confidence"], 1.5, r"must be in \[0, 1\]"),
        (["pair_probabilities", "ids"], ["a", "b"], "does not match 2 ids"),
        (["model", "sha256"], KeyError, "missing field 'sha256'"),
        (["pair_probabilities", "dense", "data"], b"\x00\x00\xc0\x7f" * 9, r"finite and in \[0, 1\]"),
        (["groups", 0, "id"], 3, "must be a string"),
        (["groups", 0, "id"], "", "non-empty"),
        (["groups", 0, "age_s"], -1.0, "must be >= 0"),
        (["groups", 0, "first_seen_ns"], KeyError, "missing field 'first_seen_ns'"),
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
