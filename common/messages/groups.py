"""``growl.groups`` v2: the tracked interaction groups in one frame, on ``groups/<robot>`` (pub/sub and query).

Always a complete snapshot of the frame (never one message per group), so a group that dissolved
simply is not in the next payload.

Fields: ``schema``, ``v`` (2), ``robot``, ``seq`` and ``stamp_ns`` (of the source camera frame or
tracker frame), ``frame_id`` (coordinate frame of positions, see people.py), ``people`` (every person
considered, the person maps of people.py, including singletons), ``groups`` (the confirmed group
tracks seen in this frame: ``{"id": str, "members": [person id, ...] (>= 2), "confidence": float in
[0, 1] | nil, "center": [x, y], "first_seen_ns": int, "age_s": float}``; ``id`` is a group track id,
stable across frames), ``tentative`` (the same maps for tracks seen but not yet confirmed; members of
``groups`` and ``tentative`` together are disjoint), ``pair_probabilities`` (nil, or ``{"ids":
[person id, ...], "dense": array float32 (n, n)}`` for n <= ``MAX_DENSE_PAIR_PEOPLE``, else
``{"ids": [...], "sparse": {"i": array int32, "j": array int32, "p": array float32}}``: the pairs
i < j with p >= ``SPARSE_PAIR_FLOOR``, at most ``MAX_SPARSE_PAIRS`` of the most probable; a pair
absent from it is below the floor), ``model`` (``{"method", "model_id", "sha256"}``), ``latency_ms``
(publish time minus ``stamp_ns``, float), ``trace`` (trace.py; detector, orientation and grouper stages).

v1 had an integer ``id`` meaning "index in this payload"; v2 changes what ``id`` means, so it is a
major revision (docs/PROTOCOL.md, "Versioning").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from common.messages import codec
from common.messages.codec import LimitError, MessageError
from common.messages.limits import LIMITS
from common.messages.people import PersonEntry, decode_people_list, encode_person
from common.messages.trace import Stage, decode_trace, encode_trace

SCHEMA = "growl.groups"
VERSION = 2

# The pair-probability matrix is bounded so a payload cannot grow with the square of the people:
# dense up to this many people (32 x 32 float32 = 4 KB), sparse above it.
MAX_DENSE_PAIR_PEOPLE = 32
SPARSE_PAIR_FLOOR = 0.05  # sparse form: pairs below this probability are left out
MAX_SPARSE_PAIRS = 4096  # sparse form: at most this many pairs (the most probable), 48 KB


@dataclass(frozen=True)
class SparsePairs:
    """Pair probabilities as ``(i, j, p)`` triples, ``i < j`` indices into the payload's pair ids."""

    i: np.ndarray  # int32
    j: np.ndarray  # int32
    p: np.ndarray  # float32

    @classmethod
    def from_triples(cls, i: np.ndarray, j: np.ndarray, p: np.ndarray) -> SparsePairs:
        """The bounded sparse form of any set of pairs: i < j, p >= floor, at most ``MAX_SPARSE_PAIRS``
        of the most probable (ties by position), sorted by (i, j)."""
        i, j, p = (np.asarray(a).ravel() for a in (i, j, p))
        lo, hi = np.minimum(i, j), np.maximum(i, j)
        keep = (lo != hi) & (p >= SPARSE_PAIR_FLOOR)
        lo, hi, p = lo[keep], hi[keep], np.clip(p[keep], 0.0, 1.0)
        if len(p) > MAX_SPARSE_PAIRS:
            top = np.argsort(-p, kind="stable")[:MAX_SPARSE_PAIRS]
            lo, hi, p = lo[top], hi[top], p[top]
        order = np.lexsort((hi, lo))
        return cls(lo[order].astype(np.int32), hi[order].astype(np.int32), p[order].astype(np.float32))

    @classmethod
    def from_dense(cls, matrix: np.ndarray) -> SparsePairs:
        """The upper triangle of a symmetric (n, n) matrix, bounded as in ``from_triples``."""
        m = np.asarray(matrix)
        i, j = np.nonzero(np.triu(m >= SPARSE_PAIR_FLOOR, k=1))
        return cls.from_triples(i, j, m[i, j])

    def __len__(self) -> int:
        return len(self.p)


@dataclass(frozen=True)
class GroupEntry:
    """One group track seen in the frame: ``id`` stays the same from frame to frame."""

    id: str
    members: tuple[str, ...]
    confidence: float | None
    center: tuple[float, float]
    first_seen_ns: int = 0
    age_s: float = 0.0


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
    pair_probabilities: np.ndarray | None = None  # dense (n, n) float32, order of pair_ids
    trace: tuple[Stage, ...] = ()
    tentative: tuple[GroupEntry, ...] = ()  # seen, not yet confirmed
    pair_sparse: SparsePairs | None = None  # instead of pair_probabilities above MAX_DENSE_PAIR_PEOPLE

    def member_groups(self) -> tuple[tuple[str, ...], ...]:
        return tuple(g.members for g in self.groups)


def _encode_pairs(msg: Groups) -> dict[str, Any] | None:
    if msg.pair_probabilities is None and msg.pair_sparse is None:
        return None
    ids = list(msg.pair_ids or ())
    sparse = msg.pair_sparse
    if msg.pair_probabilities is not None:
        matrix = np.asarray(msg.pair_probabilities, dtype=np.float32)
        if matrix.shape != (len(ids), len(ids)):
            raise MessageError(f"{SCHEMA}: pair_probabilities is {matrix.shape} but there are {len(ids)} pair_ids")
        if len(ids) <= MAX_DENSE_PAIR_PEOPLE:
            return {"ids": ids, "dense": codec.encode_array(matrix)}
        sparse = SparsePairs.from_dense(matrix)
    assert sparse is not None
    if len(sparse) and int(max(sparse.i.max(), sparse.j.max())) >= len(ids):
        raise MessageError(f"{SCHEMA}: pair_sparse indexes beyond its {len(ids)} pair_ids")
    sparse = SparsePairs.from_triples(sparse.i, sparse.j, sparse.p)  # bounded whatever was given
    return {
        "ids": ids,
        "sparse": {"i": codec.encode_array(sparse.i), "j": codec.encode_array(sparse.j), "p": codec.encode_array(sparse.p)},
    }


def _encode_group(g: GroupEntry) -> dict[str, Any]:
    return {
        "id": str(g.id),
        "members": list(g.members),
        "confidence": None if g.confidence is None else float(g.confidence),
        "center": [float(g.center[0]), float(g.center[1])],
        "first_seen_ns": int(g.first_seen_ns),
        "age_s": float(g.age_s),
    }


def encode(msg: Groups) -> bytes:
    pairs = _encode_pairs(msg)
    return codec.pack(
        SCHEMA,
        VERSION,
        {
            "robot": msg.robot,
            "seq": int(msg.seq),
            "stamp_ns": int(msg.stamp_ns),
            "frame_id": msg.frame_id,
            "people": [encode_person(p) for p in msg.people],
            "groups": [_encode_group(g) for g in msg.groups],
            "tentative": [_encode_group(g) for g in msg.tentative],
            "pair_probabilities": pairs,
            "model": {"method": msg.model.method, "model_id": msg.model.model_id, "sha256": msg.model.sha256},
            "latency_ms": float(msg.latency_ms),
            "trace": encode_trace(msg.trace),
        },
    )


def _decode_group(g: Any, gw: str, known: set[str], used: set[str], ids: set[str]) -> GroupEntry:
    m = codec.as_map(g, gw)
    gid = codec.as_id(codec.field(m, "id", gw), f"{gw}.id")
    if not gid:
        raise MessageError(f"{gw}.id: must be a non-empty string")
    if gid in ids:
        raise MessageError(f"{gw}.id: {gid!r} is used by two groups")
    ids.add(gid)
    members = tuple(
        codec.as_id(x, f"{gw}.members[{j}]")
        for j, x in enumerate(codec.as_list(codec.field(m, "members", gw), f"{gw}.members", LIMITS.people))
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
    center = codec.as_list(codec.field(m, "center", gw), f"{gw}.center", 2)
    if len(center) != 2:
        raise MessageError(f"{gw}.center: must be [x, y]")
    age = codec.as_float(codec.field(m, "age_s", gw), f"{gw}.age_s")
    if age < 0:
        raise MessageError(f"{gw}.age_s: must be >= 0, got {age}")
    return GroupEntry(
        gid,
        members,
        conf,
        (
            codec.as_float(center[0], f"{gw}.center[0]", LIMITS.position_abs_m),
            codec.as_float(center[1], f"{gw}.center[1]", LIMITS.position_abs_m),
        ),
        codec.as_int(codec.field(m, "first_seen_ns", gw), f"{gw}.first_seen_ns", 0),
        age,
    )


def _check_probabilities(p: np.ndarray, where: str) -> None:
    with np.errstate(invalid="ignore"):
        in_range = bool(np.all((p >= 0.0) & (p <= 1.0)))  # False for NaN too
    if not in_range:
        raise MessageError(f"{where}: probabilities must be finite and in [0, 1]")


def _decode_pairs(pairs: Any, pw: str) -> tuple[tuple[str, ...], np.ndarray | None, SparsePairs | None]:
    pm = codec.as_map(pairs, pw)
    ids = tuple(
        codec.as_id(x, f"{pw}.ids[{j}]")
        for j, x in enumerate(codec.as_list(codec.field(pm, "ids", pw), f"{pw}.ids", LIMITS.people))
    )
    n = len(ids)
    if ("dense" in pm) == ("sparse" in pm):
        raise MessageError(f"{pw}: needs exactly one of 'dense' and 'sparse'")
    if "dense" in pm:
        if n > MAX_DENSE_PAIR_PEOPLE:
            raise LimitError(f"{pw}.dense: {n} ids > limit {MAX_DENSE_PAIR_PEOPLE} for a dense matrix (use 'sparse')")
        matrix = codec.decode_array(pm["dense"], f"{pw}.dense", dtypes=["<f4"], ndim=2)
        if matrix.shape != (n, n):
            raise MessageError(f"{pw}.dense: shape {matrix.shape} does not match {n} ids")
        _check_probabilities(matrix, f"{pw}.dense")
        return ids, matrix, None
    sw = f"{pw}.sparse"
    sm = codec.as_map(pm["sparse"], sw)
    i, j = (codec.decode_array(codec.field(sm, k, sw), f"{sw}.{k}", dtypes=["<i4"], ndim=1) for k in ("i", "j"))
    p = codec.decode_array(codec.field(sm, "p", sw), f"{sw}.p", dtypes=["<f4"], ndim=1)
    if not len(i) == len(j) == len(p):
        raise MessageError(f"{sw}: i, j and p must have the same length, got {len(i)}, {len(j)}, {len(p)}")
    if len(p) > MAX_SPARSE_PAIRS:
        raise LimitError(f"{sw}: {len(p)} pairs > limit {MAX_SPARSE_PAIRS}")
    if len(p) and not (int(i.min()) >= 0 and int(j.max()) < n and bool(np.all(i < j))):
        raise MessageError(f"{sw}: indices must satisfy 0 <= i < j < {n}")
    if len(np.unique(i.astype(np.int64) * n + j)) != len(p):
        raise MessageError(f"{sw}: a pair is listed twice")
    _check_probabilities(p, f"{sw}.p")
    return ids, None, SparsePairs(i, j, p)


def decode(data: bytes) -> Groups:
    obj = codec.unpack(data, SCHEMA, VERSION)
    w = SCHEMA
    people = decode_people_list(codec.field(obj, "people", w), f"{w}.people")
    known = {p.id for p in people}
    used: set[str] = set()
    ids: set[str] = set()
    groups = tuple(
        _decode_group(g, f"{w}.groups[{i}]", known, used, ids)
        for i, g in enumerate(codec.as_list(codec.field(obj, "groups", w), f"{w}.groups", LIMITS.groups))
    )
    tentative = tuple(
        _decode_group(g, f"{w}.tentative[{i}]", known, used, ids)
        for i, g in enumerate(codec.as_list(obj.get("tentative", []), f"{w}.tentative", LIMITS.groups))
    )
    pair_ids, pair_matrix, pair_sparse = None, None, None
    if obj.get("pair_probabilities") is not None:
        pair_ids, pair_matrix, pair_sparse = _decode_pairs(obj["pair_probabilities"], f"{w}.pair_probabilities")
    mm = codec.as_map(codec.field(obj, "model", w), f"{w}.model")
    model = GroupModel(
        *(codec.as_str(codec.field(mm, k, f"{w}.model"), f"{w}.model.{k}") for k in ("method", "model_id", "sha256"))
    )
    return Groups(
        robot=codec.as_id(codec.field(obj, "robot", w), f"{w}.robot"),
        seq=codec.as_int(codec.field(obj, "seq", w), f"{w}.seq", 0),
        stamp_ns=codec.as_int(codec.field(obj, "stamp_ns", w), f"{w}.stamp_ns", 0),
        people=people,
        groups=groups,
        model=model,
        latency_ms=codec.as_float(codec.field(obj, "latency_ms", w), f"{w}.latency_ms"),
        frame_id=codec.as_id(obj.get("frame_id", "robot"), f"{w}.frame_id"),
        pair_ids=pair_ids,
        pair_probabilities=pair_matrix,
        trace=decode_trace(obj.get("trace", []), f"{w}.trace"),
        tentative=tentative,
        pair_sparse=pair_sparse,
    )
