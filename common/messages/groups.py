"""``growl.groups`` v1: the interaction groups in one frame, on ``groups/<robot>`` (pub/sub and query).

Always a complete snapshot of the frame (never one message per group), so a group that dissolved
simply is not in the next payload.

Fields: ``schema``, ``v`` (1), ``robot``, ``seq`` and ``stamp_ns`` (of the source camera frame or
tracker frame), ``frame_id`` (coordinate frame of positions, see people.py), ``people`` (every person
considered, the person maps of people.py, including singletons), ``groups`` (list of
``{"id": int, "members": [person id, ...] (>= 2), "confidence": float in [0, 1] | nil,
"center": [x, y]}``), ``pair_probabilities`` (nil, or ``{"ids": [person id, ...], "matrix":
array float32 (n, n)}`` same-group probability per pair in ``ids`` order), ``model``
(``{"method", "model_id", "sha256"}`` of the grouper), ``latency_ms`` (publish time minus
``stamp_ns``, float), ``trace`` (trace.py; detector, orientation and grouper stages).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from common.messages import codec
from common.messages.codec import MessageError
from common.messages.people import PersonEntry, decode_people_list, encode_person
from common.messages.trace import Stage, decode_trace, encode_trace

SCHEMA = "growl.groups"
VERSION = 1


@dataclass(frozen=True)
class GroupEntry:
    id: int
    members: tuple[str, ...]
    confidence: float | None
    center: tuple[float, float]


@dataclass(frozen=True)
class GroupModel:
    method: str
    model_id: str
    sha256: str


@dataclass(frozen=True)
class Groups:
    robot: str
    seq: int
    stamp_ns: int
    people: tuple[PersonEntry, ...]
    groups: tuple[GroupEntry, ...]
    model: GroupModel
    latency_ms: float
    frame_id: str = "robot"
    pair_ids: tuple[str, ...] | None = None
    pair_probabilities: np.ndarray | None = None  # (n, n) float32, order of pair_ids
    trace: tuple[Stage, ...] = ()

    def member_groups(self) -> tuple[tuple[str, ...], ...]:
        return tuple(g.members for g in self.groups)


def encode(msg: Groups) -> bytes:
    pairs = None
    if msg.pair_probabilities is not None:
        ids = list(msg.pair_ids or ())
        matrix = np.asarray(msg.pair_probabilities, dtype=np.float32)
        if matrix.shape != (len(ids), len(ids)):
            raise MessageError(f"{SCHEMA}: pair_probabilities is {matrix.shape} but there are {len(ids)} pair_ids")
        pairs = {"ids": ids, "matrix": codec.encode_array(matrix)}
    return codec.pack(
        SCHEMA,
        VERSION,
        {
            "robot": msg.robot,
            "seq": int(msg.seq),
            "stamp_ns": int(msg.stamp_ns),
            "frame_id": msg.frame_id,
            "people": [encode_person(p) for p in msg.people],
            "groups": [
                {
                    "id": int(g.id),
                    "members": list(g.members),
                    "confidence": None if g.confidence is None else float(g.confidence),
                    "center": [float(g.center[0]), float(g.center[1])],
                }
                for g in msg.groups
            ],
            "pair_probabilities": pairs,
            "model": {"method": msg.model.method, "model_id": msg.model.model_id, "sha256": msg.model.sha256},
            "latency_ms": float(msg.latency_ms),
            "trace": encode_trace(msg.trace),
        },
    )


def decode(data: bytes) -> Groups:
    obj = codec.unpack(data, SCHEMA, VERSION)
    w = SCHEMA
    people = decode_people_list(codec.field(obj, "people", w), f"{w}.people")
    known = {p.id for p in people}
    groups = []
    used: set[str] = set()
    for i, g in enumerate(codec.as_list(codec.field(obj, "groups", w), f"{w}.groups")):
        gw = f"{w}.groups[{i}]"
        m = codec.as_map(g, gw)
        members = tuple(
            codec.as_str(x, f"{gw}.members[{j}]")
            for j, x in enumerate(codec.as_list(codec.field(m, "members", gw), f"{gw}.members"))
        )
        if len(members) < 2:
            raise MessageError(f"{gw}.members: a group has at least 2 members, got {len(members)}")
        for pid in members:
            if pid not in known:
                raise MessageError(f"{gw}.members: {pid!r} is not in people")
            if pid in used:
                raise MessageError(f"{gw}.members: {pid!r} is in two groups")
            used.add(pid)
        conf = codec.as_opt_float(m.get("confidence"), f"{gw}.confidence")
        if conf is not None and not 0.0 <= conf <= 1.0:
            raise MessageError(f"{gw}.confidence: must be in [0, 1], got {conf}")
        center = codec.as_list(codec.field(m, "center", gw), f"{gw}.center")
        if len(center) != 2:
            raise MessageError(f"{gw}.center: must be [x, y]")
        groups.append(
            GroupEntry(
                codec.as_int(codec.field(m, "id", gw), f"{gw}.id", 0),
                members,
                conf,
                (codec.as_float(center[0], f"{gw}.center[0]"), codec.as_float(center[1], f"{gw}.center[1]")),
            )
        )
    pair_ids = pair_matrix = None
    pairs = obj.get("pair_probabilities")
    if pairs is not None:
        pw = f"{w}.pair_probabilities"
        pm = codec.as_map(pairs, pw)
        pair_ids = tuple(
            codec.as_str(x, f"{pw}.ids[{j}]") for j, x in enumerate(codec.as_list(codec.field(pm, "ids", pw), f"{pw}.ids"))
        )
        pair_matrix = codec.decode_array(codec.field(pm, "matrix", pw), f"{pw}.matrix", dtypes=["<f4"], ndim=2)
        if pair_matrix.shape != (len(pair_ids), len(pair_ids)):
            raise MessageError(f"{pw}.matrix: shape {pair_matrix.shape} does not match {len(pair_ids)} ids")
        with np.errstate(invalid="ignore"):
            in_range = bool(np.all((pair_matrix >= 0.0) & (pair_matrix <= 1.0)))  # False for NaN too
        if not in_range:
            raise MessageError(f"{pw}.matrix: probabilities must be finite and in [0, 1]")
    mm = codec.as_map(codec.field(obj, "model", w), f"{w}.model")
    model = GroupModel(
        *(codec.as_str(codec.field(mm, k, f"{w}.model"), f"{w}.model.{k}") for k in ("method", "model_id", "sha256"))
    )
    return Groups(
        robot=codec.as_str(codec.field(obj, "robot", w), f"{w}.robot"),
        seq=codec.as_int(codec.field(obj, "seq", w), f"{w}.seq", 0),
        stamp_ns=codec.as_int(codec.field(obj, "stamp_ns", w), f"{w}.stamp_ns", 0),
        people=people,
        groups=tuple(groups),
        model=model,
        latency_ms=codec.as_float(codec.field(obj, "latency_ms", w), f"{w}.latency_ms"),
        frame_id=codec.as_str(obj.get("frame_id", "robot"), f"{w}.frame_id"),
        pair_ids=pair_ids,
        pair_probabilities=pair_matrix,
        trace=decode_trace(obj.get("trace", []), f"{w}.trace"),
    )
