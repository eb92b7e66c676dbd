"""``growl.detections`` v1: the people boxes found in one camera frame, on ``<ns>/<robot>/detections``.

Fields: ``schema``, ``v`` (1), ``robot``, ``seq`` and ``stamp_ns`` (copied from the camera frame),
``camera`` (the frame's camera map, so consumers need not have seen the frame),
``detections`` (list of ``{"box": [x0, y0, x1, y1] pixels, "score": float}``), ``trace`` (trace.py).
An empty ``detections`` list is a valid result (nobody seen) and is still published.
"""

from __future__ import annotations

from dataclasses import dataclass

from common.messages import codec
from common.messages.camera_frame import decode_camera
from common.messages.trace import Stage, decode_trace, encode_trace

SCHEMA = "growl.detections"
VERSION = 1


@dataclass(frozen=True)
class BoxDetection:
    box: tuple[float, float, float, float]  # x0, y0, x1, y1 in pixels
    score: float


@dataclass(frozen=True)
class Detections:
    robot: str
    seq: int
    stamp_ns: int
    camera: dict[str, float]
    detections: tuple[BoxDetection, ...]
    trace: tuple[Stage, ...] = ()


def encode(msg: Detections) -> bytes:
    return codec.pack(SCHEMA, VERSION, {
        "robot": msg.robot,
        "seq": int(msg.seq),
        "stamp_ns": int(msg.stamp_ns),
        "camera": dict(msg.camera),
        "detections": [{"box": [float(v) for v in d.box], "score": float(d.score)} for d in msg.detections],
        "trace": encode_trace(msg.trace),
    })


def decode(data: bytes) -> Detections:
    obj = codec.unpack(data, SCHEMA, VERSION)
    w = SCHEMA
    dets = []
    for i, d in enumerate(codec.as_list(codec.field(obj, "detections", w), f"{w}.detections")):
        dw = f"{w}.detections[{i}]"
        m = codec.as_map(d, dw)
        dets.append(BoxDetection(codec.as_box(codec.field(m, "box", dw), f"{dw}.box"),
                                 codec.as_float(codec.field(m, "score", dw), f"{dw}.score")))
    return Detections(
        robot=codec.as_str(codec.field(obj, "robot", w), f"{w}.robot"),
        seq=codec.as_int(codec.field(obj, "seq", w), f"{w}.seq", 0),
        stamp_ns=codec.as_int(codec.field(obj, "stamp_ns", w), f"{w}.stamp_ns", 0),
        camera=decode_camera(codec.field(obj, "camera", w), f"{w}.camera"),
        detections=tuple(dets),
        trace=decode_trace(obj.get("trace", []), f"{w}.trace"),
    )
