"""``growl.people`` v1: people placed on the floor plane, on ``<ns>/<robot>/people``.

Produced by the orientation service (robot-centric mode) or by any external tracker, e.g. a
ceiling camera or the dataset replay tool (third-person mode). The grouper consumes it.

Fields: ``schema``, ``v`` (1), ``robot``, ``seq``, ``stamp_ns`` (capture time of the source frame),
``frame_id`` (coordinate frame of x/y: ``"robot"`` = x forward, y left, metres, or any name an
external tracker uses, e.g. ``"salsa_ps"``), ``source`` (str), ``people`` (list of person maps:
``{"id": str, "x": m, "y": m, "theta": rad CCW from +x, "box": [x0,y0,x1,y1] | nil,
"score": float | nil, "depth_m": float | nil, "track": map | nil}``; ids unique in the frame), ``trace`` (trace.py).

``track`` (minor revision, optional): what a tracker knows of the person, ``{"age_s": s since the
track began, "hits": frames it was measured in, "velocity": [vx, vy] m/s in frame_id}``. The
orientation service's people are tracks: ``id`` is the track id (stable while the person stays in
view, never reused by the process) and every person has a ``track``.

In Python a person's ``box`` and ``score`` are one ``common.detection.Detection`` (``PersonEntry.detection``):
the detection the person was placed from, carried unchanged from the detector. So on the wire ``box``
and ``score`` are both given (a detected person) or both nil (a person from an external tracker); a
payload with only one of them is rejected, naming the person. The detection's floor ``position``
is not on this wire (``x`` and ``y`` are the placed position), so it decodes as ``None``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from common.detection import BoxXYXY, Detection
from common.messages import codec
from common.messages.codec import MessageError
from common.messages.limits import LIMITS
from common.messages.trace import Stage, decode_trace, encode_trace
from common.scene import Frame, Person

SCHEMA = "growl.people"
VERSION = 1


@dataclass(frozen=True)
class TrackInfo:
    """A tracked person's track: ``age_s`` since it began (s), ``hits`` (frames it was measured in)
    and its velocity ``vx``, ``vy`` (m/s, in the payload's ``frame_id``)."""

    age_s: float
    hits: int
    vx: float
    vy: float


@dataclass(frozen=True)
class PersonEntry:
    """One person on the floor plane: ``x``, ``y`` metres in ``People.frame_id``, ``theta`` radians
    CCW from +x; ``detection`` is what the detector found (``None`` for an external tracker's
    people) and ``depth_m`` the depth the placement measured in its box (metres, or ``None``)."""

    id: str
    x: float
    y: float
    theta: float
    detection: Detection | None = None
    depth_m: float | None = None
    track: TrackInfo | None = None

    @property
    def box(self) -> BoxXYXY | None:
        """The detection's pixel box, if the person was detected."""
        return None if self.detection is None else self.detection.box

    @property
    def score(self) -> float | None:
        """The detection's score, if the person was detected."""
        return None if self.detection is None else self.detection.score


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
    return {
        "id": p.id,
        "x": float(p.x),
        "y": float(p.y),
        "theta": float(p.theta),
        "box": None if p.box is None else [float(v) for v in p.box],
        "score": None if p.score is None else float(p.score),
        "depth_m": None if p.depth_m is None else float(p.depth_m),
        **({} if p.track is None else {"track": encode_track(p.track)}),
    }


def encode_track(t: TrackInfo) -> dict[str, Any]:
    return {"age_s": float(t.age_s), "hits": int(t.hits), "velocity": [float(t.vx), float(t.vy)]}


def decode_track(value: Any, where: str) -> TrackInfo | None:
    """A person's optional ``track`` map: age >= 0 s, hits >= 1, a finite [vx, vy] velocity."""
    if value is None:
        return None
    m = codec.as_map(value, where, LIMITS.camera_entries)
    age = codec.as_float(codec.field(m, "age_s", where), f"{where}.age_s", LIMITS.position_abs_m)
    if age < 0:
        raise MessageError(f"{where}.age_s: must be >= 0, got {age}")
    hits = codec.as_int(codec.field(m, "hits", where), f"{where}.hits", 1)
    v = codec.as_list(codec.field(m, "velocity", where), f"{where}.velocity", 2)
    if len(v) != 2:
        raise MessageError(f"{where}.velocity: must be [vx, vy], got {len(v)} numbers")
    vx, vy = (codec.as_float(v[i], f"{where}.velocity[{i}]", LIMITS.position_abs_m) for i in range(2))
    return TrackInfo(age, hits, vx, vy)


def decode_people_list(value: Any, where: str) -> tuple[PersonEntry, ...]:
    out: list[PersonEntry] = []
    seen: set[str] = set()
    # the count is checked before any entry: the grouper's cost grows with the pairs of people
    for i, item in enumerate(codec.as_list(value, where, LIMITS.people)):
        w = f"{where}[{i}]"
        m = codec.as_map(item, w)
        pid = codec.as_id(codec.field(m, "id", w), f"{w}.id")
        if pid in seen:
            raise MessageError(f"{w}.id: duplicate person id {pid!r} (ids must be unique within a payload)")
        seen.add(pid)
        out.append(
            PersonEntry(
                id=pid,
                x=codec.as_float(codec.field(m, "x", w), f"{w}.x", LIMITS.position_abs_m),
                y=codec.as_float(codec.field(m, "y", w), f"{w}.y", LIMITS.position_abs_m),
                theta=codec.as_float(codec.field(m, "theta", w), f"{w}.theta", LIMITS.angle_abs_rad),
                detection=_decode_detection(m, w),
                depth_m=codec.as_opt_float(m.get("depth_m"), f"{w}.depth_m", LIMITS.position_abs_m),
                track=decode_track(m.get("track"), f"{w}.track"),
            )
        )
    return tuple(out)


def _decode_detection(m: dict[str, Any], where: str) -> Detection | None:
    """The person's detection from its ``box`` and ``score`` fields (both or neither)."""
    box, score = m.get("box"), m.get("score")
    if box is None and score is None:
        return None
    if box is None or score is None:
        given, missing = ("score", "box") if box is None else ("box", "score")
        raise MessageError(f"{where}.{missing}: nil while {given} is given (box and score are one detection: both or neither)")
    return Detection(codec.as_box(box, f"{where}.box"), codec.as_float(score, f"{where}.score"))


def encode(msg: People) -> bytes:
    return codec.pack(
        SCHEMA,
        VERSION,
        {
            "robot": msg.robot,
            "seq": int(msg.seq),
            "stamp_ns": int(msg.stamp_ns),
            "frame_id": msg.frame_id,
            "source": msg.source,
            "people": [encode_person(p) for p in msg.people],
            "trace": encode_trace(msg.trace),
        },
    )


def decode(data: bytes) -> People:
    obj = codec.unpack(data, SCHEMA, VERSION)
    w = SCHEMA
    return People(
        robot=codec.as_id(codec.field(obj, "robot", w), f"{w}.robot"),
        seq=codec.as_int(codec.field(obj, "seq", w), f"{w}.seq", 0),
        stamp_ns=codec.as_stamp(codec.field(obj, "stamp_ns", w), f"{w}.stamp_ns"),
        people=decode_people_list(codec.field(obj, "people", w), f"{w}.people"),
        frame_id=codec.as_id(obj.get("frame_id", "robot"), f"{w}.frame_id"),
        source=codec.as_str(obj.get("source", ""), f"{w}.source"),
        trace=decode_trace(obj.get("trace", []), f"{w}.trace"),
    )
