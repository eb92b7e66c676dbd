"""``growl.detections`` v1: the people boxes found in one camera frame, on ``<ns>/<robot>/detections``.

Fields: ``schema``, ``v`` (1), ``robot``, ``seq`` and ``stamp_ns`` (copied from the camera frame),
``camera`` (the frame's camera map, so consumers need not have seen the frame),
``detections`` (list of ``{"box": [x0, y0, x1, y1] pixels, "score": float, "position": [x, y] | nil}``;
``position`` is the floor position in the robot frame, metres, where the backend measures it;
optionally ``"colours"`` (minor revision): the person's colour signature, a list of 6 entries,
each a number in [0, 1] or nil where that band was not seen, ``common.colour_signature``), ``trace`` (trace.py),
and optionally ``odom`` (minor revision): the camera frame's robot pose, copied through unchanged
(``camera_frame.OdomPose``; absent or nil when the frame had none).
An empty ``detections`` list is a valid result (nobody seen) and is still published. Each entry
decodes to a ``common.detection.Detection``, the type the detector backends return.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from common.colour_signature import SIGNATURE_SIZE
from common.detection import Detection
from common.messages import codec
from common.messages.camera_frame import OdomPose, decode_camera, decode_odom, encode_odom
from common.messages.limits import LIMITS
from common.messages.trace import Stage, decode_trace, encode_trace

SCHEMA = "growl.detections"
VERSION = 1


@dataclass(frozen=True)
class Detections:
    robot: str
    seq: int
    stamp_ns: int
    camera: dict[str, float]
    detections: tuple[Detection, ...]
    trace: tuple[Stage, ...] = ()
    odom: OdomPose | None = None


def encode(msg: Detections) -> bytes:
    return codec.pack(
        SCHEMA,
        VERSION,
        {
            "robot": msg.robot,
            "seq": int(msg.seq),
            "stamp_ns": int(msg.stamp_ns),
            "camera": dict(msg.camera),
            "detections": [
                {
                    "box": [float(v) for v in d.box],
                    "score": float(d.score),
                    "position": None if d.position is None else [float(d.position[0]), float(d.position[1])],
                    **({} if d.colours is None else {"colours": [None if math.isnan(v) else v for v in d.colours]}),
                }
                for d in msg.detections
            ],
            "trace": encode_trace(msg.trace),
            **({} if msg.odom is None else {"odom": encode_odom(msg.odom)}),
        },
    )


def _decode_colours(value: object, where: str) -> tuple[float, ...] | None:
    if value is None:
        return None
    entries = codec.as_list(value, where, SIGNATURE_SIZE)
    if len(entries) != SIGNATURE_SIZE:
        raise codec.MessageError(f"{where}: must have {SIGNATURE_SIZE} entries, got {len(entries)}")
    out = tuple(math.nan if v is None else codec.as_float(v, f"{where}[{i}]") for i, v in enumerate(entries))
    bad = [i for i, v in enumerate(out) if not (math.isnan(v) or 0.0 <= v <= 1.0)]
    if bad:
        raise codec.MessageError(f"{where}[{bad[0]}]: must be in [0, 1] or nil, got {out[bad[0]]!r}")
    return out


def decode(data: bytes) -> Detections:
    obj = codec.unpack(data, SCHEMA, VERSION)
    w = SCHEMA
    dets = []
    # the count is checked before any entry: each one costs the orientation service a network crop
    for i, d in enumerate(codec.as_list(codec.field(obj, "detections", w), f"{w}.detections", LIMITS.detections)):
        dw = f"{w}.detections[{i}]"
        m = codec.as_map(d, dw)
        position = m.get("position")
        if position is not None:
            xy = codec.as_list(position, f"{dw}.position", 2)
            if len(xy) != 2:
                raise codec.MessageError(f"{dw}.position: must be [x, y], got {len(xy)} numbers")
            position = (
                codec.as_float(xy[0], f"{dw}.position[0]", LIMITS.position_abs_m),
                codec.as_float(xy[1], f"{dw}.position[1]", LIMITS.position_abs_m),
            )
        dets.append(
            Detection(
                codec.as_box(codec.field(m, "box", dw), f"{dw}.box"),
                codec.as_float(codec.field(m, "score", dw), f"{dw}.score"),
                position,
                _decode_colours(m.get("colours"), f"{dw}.colours"),
            )
        )
    return Detections(
        robot=codec.as_id(codec.field(obj, "robot", w), f"{w}.robot"),
        seq=codec.as_int(codec.field(obj, "seq", w), f"{w}.seq", 0),
        stamp_ns=codec.as_stamp(codec.field(obj, "stamp_ns", w), f"{w}.stamp_ns"),
        camera=decode_camera(codec.field(obj, "camera", w), f"{w}.camera"),
        detections=tuple(dets),
        trace=decode_trace(obj.get("trace", []), f"{w}.trace"),
        odom=decode_odom(obj.get("odom"), f"{w}.odom"),
    )
