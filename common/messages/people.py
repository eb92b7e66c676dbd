"""``growl.people`` v1: people placed on the floor plane, on ``<ns>/<robot>/people``.

Produced by the orientation service (robot-centric mode) or by any external tracker, e.g. a
ceiling camera or the dataset replay tool (third-person mode). The grouper consumes it.

Fields: ``schema``, ``v`` (1), ``robot``, ``seq``, ``stamp_ns`` (capture time of the source frame),
``frame_id`` (coordinate frame of x/y: ``"robot"`` = x forward, y left, metres, or any name an
external tracker uses, e.g. ``"salsa_ps"``), ``source`` (str), ``people`` (list of person maps:
``{"id": str, "x": m, "y": m, "theta": rad CCW from +x, "box": [x0,y0,x1,y1] | nil,
"score": float | nil, "depth_m": float | nil}``; ids unique in the frame), ``trace`` (trace.py).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from common.messages import codec
from common.messages.codec import MessageError
from common.messages.trace import Stage, decode_trace, encode_trace
from common.scene import Frame, Person

SCHEMA = "growl.people"
VERSION = 1


@dataclass(frozen=True)
class PersonEntry:
    id: str
    x: float
    y: float
    theta: float
    box: tuple[float, float, float, float] | None = None
    score: float | None = None
    depth_m: float | None = None


@dataclass(frozen=True)
class People:
    robot: str
    seq: int
    stamp_ns: int
    people: tuple[PersonEntry, ...]
    frame_id: str = "robot"
    source: str = ""
    trace: tuple[Stage, ...] = ()

    def to_frame(self) -> Frame:
        """The scene-model ``Frame`` the grouping methods take (no ground-truth groups)."""
        return Frame(frame=str(self.seq), people=tuple(Person(p.id, p.x, p.y, p.theta) for p in self.people))


def encode_person(p: PersonEntry) -> dict[str, Any]:
    return {"id": p.id, "x": float(p.x), "y": float(p.y), "theta": float(p.theta),
            "box": None if p.box is None else [float(v) for v in p.box],
            "score": None if p.score is None else float(p.score),
            "depth_m": None if p.depth_m is None else float(p.depth_m)}


def decode_people_list(value: Any, where: str) -> tuple[PersonEntry, ...]:
    out: list[PersonEntry] = []
    seen: set[str] = set()
    for i, item in enumerate(codec.as_list(value, where)):
        w = f"{where}[{i}]"
        m = codec.as_map(item, w)
        pid = codec.as_str(codec.field(m, "id", w), f"{w}.id")
        if pid in seen:
            raise MessageError(f"{w}.id: duplicate person id {pid!r}")
        seen.add(pid)
        box = m.get("box")
        out.append(PersonEntry(
            id=pid,
            x=codec.as_float(codec.field(m, "x", w), f"{w}.x"),
            y=codec.as_float(codec.field(m, "y", w), f"{w}.y"),
            theta=codec.as_float(codec.field(m, "theta", w), f"{w}.theta"),
            box=None if box is None else codec.as_box(box, f"{w}.box"),
            score=codec.as_opt_float(m.get("score"), f"{w}.score"),
            depth_m=codec.as_opt_float(m.get("depth_m"), f"{w}.depth_m"),
        ))
    return tuple(out)


def encode(msg: People) -> bytes:
    return codec.pack(SCHEMA, VERSION, {
        "robot": msg.robot, "seq": int(msg.seq), "stamp_ns": int(msg.stamp_ns),
        "frame_id": msg.frame_id, "source": msg.source,
        "people": [encode_person(p) for p in msg.people],
        "trace": encode_trace(msg.trace),
    })


def decode(data: bytes) -> People:
    obj = codec.unpack(data, SCHEMA, VERSION)
    w = SCHEMA
    return People(
        robot=codec.as_str(codec.field(obj, "robot", w), f"{w}.robot"),
        seq=codec.as_int(codec.field(obj, "seq", w), f"{w}.seq", 0),
        stamp_ns=codec.as_int(codec.field(obj, "stamp_ns", w), f"{w}.stamp_ns", 0),
        people=decode_people_list(codec.field(obj, "people", w), f"{w}.people"),
        frame_id=codec.as_str(obj.get("frame_id", "robot"), f"{w}.frame_id"),
        source=codec.as_str(obj.get("source", ""), f"{w}.source"),
        trace=decode_trace(obj.get("trace", []), f"{w}.trace"),
    )
