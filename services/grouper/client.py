"""A small client for other robot software: get or follow the groups the grouper publishes.

::

    from services.grouper.client import GroupsClient
    with GroupsClient(connect=["tcp/127.0.0.1:7447"]) as client:
        result = client.latest()            # get("groups/**"): the latest payload per robot
        for g in result.groups: print(g.robot, g.member_groups())
        client.history("robot", last=10)    # get("groups/robot?last=10")

Only needs a reachable Zenoh router (client mode, multicast scouting off); on a secured router, pass
``security=`` a role folder (any role may read groups).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from common.keys import ALL_GROUPS, GROUPS_PREFIX, check_chunk
from common.messages import MessageError, groups
from common.messages.groups import GroupEntry, Groups
from common.runtime.zenoh_config import DEFAULT_ROUTER, ZenohSettings, open_session


@dataclass
class QueryResult:
    groups: list[Groups] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)  # reply_err texts, timeouts and undecodable replies


class GroupsClient:
    def __init__(
        self,
        connect: Sequence[str] = (DEFAULT_ROUTER,),
        settings: ZenohSettings | None = None,
        open_timeout_s: float = 5.0,
        security: str | None = None,
    ) -> None:
        """``security``: a role folder of ``python -m common.security init`` (then ``connect`` is tls/...)."""
        self.settings = settings or ZenohSettings(mode="client", connect=tuple(connect), security=security)
        self.session = open_session(self.settings, timeout_s=open_timeout_s)
        self._subscribers: list[Any] = []

    def __enter__(self) -> GroupsClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        for sub in self._subscribers:
            sub.undeclare()
        self.session.close()

    def _get(self, selector: str, timeout: float, consolidate: bool) -> QueryResult:
        import zenoh

        mode = zenoh.ConsolidationMode.AUTO if consolidate else zenoh.ConsolidationMode.NONE
        out = QueryResult()
        for reply in self.session.get(selector, timeout=timeout, consolidation=mode, target=zenoh.QueryTarget.ALL):
            if reply.ok is None:
                if reply.err is None:  # zenoh promises one of the two
                    raise RuntimeError(f"{selector}: a zenoh reply carried neither a sample nor an error")
                out.errors.append(reply.err.payload.to_string())
                continue
            try:
                out.groups.append(groups.decode(reply.ok.payload.to_bytes()))
            except MessageError as exc:
                out.errors.append(f"{reply.ok.key_expr}: {exc}")
        out.groups.sort(key=lambda g: (g.robot, g.seq))
        return out

    def latest(self, robot: str = "*", timeout: float = 2.0) -> QueryResult:
        """The latest groups of ``robot`` (``*``: every robot, i.e. ``groups/**``)."""
        key = ALL_GROUPS if robot in ("*", "**") else f"{GROUPS_PREFIX}/{check_chunk(robot, 'robot id')}"
        return self._get(key, timeout, consolidate=True)

    def history(self, robot: str, last: int, timeout: float = 2.0) -> QueryResult:
        """The ``last`` most recent payloads of ``robot``, oldest first."""
        return self._get(f"{GROUPS_PREFIX}/{check_chunk(robot, 'robot id')}?last={int(last)}", timeout, consolidate=False)

    def follow(
        self, on_groups: Callable[[Groups], None], robot: str = "*", on_error: Callable[[str], None] | None = None
    ) -> None:
        """Call ``on_groups`` for every new payload (runs on a Zenoh thread: keep it short)."""
        key = ALL_GROUPS if robot in ("*", "**") else f"{GROUPS_PREFIX}/{check_chunk(robot, 'robot id')}"

        def callback(sample: Any) -> None:
            try:
                on_groups(groups.decode(sample.payload.to_bytes()))
            except MessageError as exc:
                if on_error:
                    on_error(f"{sample.key_expr}: {exc}")

        self._subscribers.append(self.session.declare_subscriber(key, callback))


def _entry_to_dict(e: GroupEntry) -> dict[str, Any]:
    return {
        "id": e.id,
        "members": list(e.members),
        "confidence": e.confidence,
        "center": list(e.center),
        "first_seen_ns": e.first_seen_ns,
        "age_s": round(e.age_s, 3),
    }


def _pairs_to_dict(g: Groups) -> dict[str, Any] | None:
    """The dense matrix as rows, or the sparse form as ``[i, j, p]`` triples (as on the wire)."""
    ids = list(g.pair_ids or ())
    if g.pair_probabilities is not None:
        return {"ids": ids, "dense": [[round(float(v), 4) for v in row] for row in g.pair_probabilities]}
    if g.pair_sparse is not None:
        sp = g.pair_sparse
        return {"ids": ids, "sparse": [[int(i), int(j), round(float(p), 4)] for i, j, p in zip(sp.i, sp.j, sp.p)]}
    return None


def groups_to_dict(g: Groups) -> dict[str, Any]:
    """A JSON-ready view of a groups payload."""
    return {
        "robot": g.robot,
        "seq": g.seq,
        "stamp_ns": g.stamp_ns,
        "frame_id": g.frame_id,
        "latency_ms": round(g.latency_ms, 3),
        "model": {"method": g.model.method, "model_id": g.model.model_id, "sha256": g.model.sha256},
        "groups": [_entry_to_dict(e) for e in g.groups],
        "tentative": [_entry_to_dict(e) for e in g.tentative],
        "people": [
            {"id": p.id, "x": p.x, "y": p.y, "theta": p.theta, "box": None if p.box is None else list(p.box)} for p in g.people
        ],
        "pair_probabilities": _pairs_to_dict(g),
        "trace": [
            {
                "service": s.service,
                "model_id": s.model_id,
                "sha256": s.sha256,
                "incarnation": s.incarnation,
                "received_ns": s.received_ns,
                "published_ns": s.published_ns,
            }
            for s in g.trace
        ],
    }


def format_groups(g: Groups) -> str:
    """One line per payload: robot, seq, latency, model, the groups and the singletons."""
    grouped = {pid for e in g.groups for pid in e.members}
    parts = []
    for e in g.groups:
        conf = "" if e.confidence is None else f" {e.confidence:.2f}"
        parts.append(f"{e.id}{{" + ",".join(e.members) + "}" + conf + f" {e.age_s:.1f} s")
    singles = [p.id for p in g.people if p.id not in grouped]
    return (
        f"groups/{g.robot} seq {g.seq} ({g.latency_ms:.1f} ms, {g.model.method} {g.model.model_id}): "
        f"{' | '.join(parts) or 'no groups'}; singletons: {','.join(singles) or '-'}"
    )
