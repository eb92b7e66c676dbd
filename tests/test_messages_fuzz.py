"""Corrupted payloads of every schema raise ``MessageError`` and nothing else: the services catch
exactly that, so any other exception type escaping a decoder would be a crash path."""

import contextlib
import random

import msgpack
import pytest

from common.detection import Detection
from common.messages import MessageError, camera_frame, detections, groups, people, service_info
from common.messages.detections import Detections
from common.messages.people import People, PersonEntry
from common.messages.service_info import ServiceInfo
from tests.test_messages import CAMERA, STAGE, make_frame, make_groups


def samples() -> dict:
    info = ServiceInfo(
        "detector",
        "r1",
        "growl",
        "1@h:2",
        1,
        "h",
        2,
        3,
        {"id": "depth", "sha256": ""},
        {"python": "3.11"},
        {"received": 5, "processed": 4, "published": 4, "dropped": 1, "rejected": 0, "unmatched": 0},
    )
    return {
        camera_frame: camera_frame.encode(make_frame(), depth_format="png"),
        detections: detections.encode(
            Detections("r1", 3, 99, dict(CAMERA), (Detection((1, 2, 3, 4), 0.9, (1.0, 2.0)),), (STAGE,))
        ),
        people: people.encode(
            People("r1", 4, 5, (PersonEntry("p0", 1.0, 2.0, 0.5, Detection((1, 2, 3, 4), 0.8), 2.2),), trace=(STAGE,))
        ),
        groups: groups.encode(make_groups()),
        service_info: service_info.encode(info),
    }


WEIRD = [
    None,
    True,
    -1,
    0,
    2**63,
    1.5,
    float("nan"),
    float("inf"),
    "",
    "x",
    b"",
    b"\x00" * 7,
    [],
    [1, "a"],
    {},
    {"a": 1},
    [1.0, 2.0, 3.0, 4.0],
    [[1, 2]],
    {"dtype": "<u2", "shape": [-1, 3], "data": b""},
    {"dtype": "<u2", "shape": [2**40, 2**40], "data": b""},
    {"format": "png", "dtype": "<u2", "shape": [4, 4], "data": b"\x89PNG"},
]


def _paths(obj, prefix=()):
    yield prefix
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj[:3]):
            yield from _paths(v, (*prefix, i))


def _set(obj, path, value):
    if not path:
        return value
    target = obj
    for p in path[:-1]:
        target = target[p]
    target[path[-1]] = value
    return obj


def _decode(module, data):
    with contextlib.suppress(MessageError):  # the one allowed failure
        module.decode(data)


@pytest.mark.parametrize("module", [camera_frame, detections, people, groups, service_info], ids=lambda m: m.SCHEMA)
def test_structural_corruption_only_raises_message_error(module):
    data = samples()[module]
    paths = list(_paths(msgpack.unpackb(data, raw=False)))
    rng = random.Random(0)
    for path in paths:
        for value in rng.sample(WEIRD, 6):
            obj = _set(msgpack.unpackb(data, raw=False), path, value)
            _decode(module, msgpack.packb(obj, use_bin_type=True))


@pytest.mark.parametrize("module", [camera_frame, detections, people, groups, service_info], ids=lambda m: m.SCHEMA)
def test_byte_corruption_only_raises_message_error(module):
    data = bytearray(samples()[module])
    rng = random.Random(1)
    for _ in range(300):
        corrupt = bytearray(data)
        for _ in range(rng.randint(1, 4)):
            corrupt[rng.randrange(len(corrupt))] = rng.randrange(256)
        if rng.random() < 0.3:
            corrupt = corrupt[: rng.randrange(len(corrupt))]
        _decode(module, bytes(corrupt))
