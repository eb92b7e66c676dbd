"""The grouper's outputs per robot: a ``groups/<robot>`` publisher and a history for each robot served.

One grouper process may serve many robots (``--robot '*'`` or a list). Each robot keeps its own
history, so ``groups/a?last=10`` returns robot a's last ten results however busy robot b is, and
``groups/**`` returns the latest of every robot. A listed robot gets its outputs when the service
starts; with ``*`` a robot gets them with its first frame, at most ``max_robots`` of them.

The worker thread creates and feeds outputs while the query thread reads them, hence the lock.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from common.keys import EveryRobotKeys, Keys, RobotSelection
from common.messages import ENCODINGS, groups
from services.grouper.history import GroupsHistory, QueryError, parse_query


@dataclass
class RobotOutput:
    """Where one robot's results go; ``last_groups`` is what was last logged as its groups."""

    keys: Keys
    publisher: Any
    history: GroupsHistory
    last_groups: tuple[tuple[str, ...], ...] | None = None


class RobotOutputs:
    def __init__(
        self,
        namespace: str,
        selection: RobotSelection,
        make_publisher: Callable[[Keys], Any],
        make_history: Callable[[Keys], GroupsHistory],
        history_capacity: int,
        max_robots: int,
    ) -> None:
        self.namespace = namespace
        self.selection = selection
        self.history_capacity = history_capacity
        self.max_robots = max_robots
        self._make_publisher = make_publisher
        self._make_history = make_history
        self._outputs: dict[str, RobotOutput] = {}
        self._lock = threading.Lock()
        for robot in selection.robots:
            self.get(robot)

    def get(self, robot: str) -> RobotOutput:
        """The outputs of ``robot``, created on first use; ``ValueError`` for a robot not served."""
        with self._lock:
            out = self._outputs.get(robot)
        if out is not None:
            return out
        if not self.selection.includes(robot):
            raise ValueError(f"robot {robot!r} is not served by this grouper (robots {self.selection.spec})")
        if len(self._outputs) >= self.max_robots:
            raise ValueError(f"robot {robot!r} refused: this grouper already serves {self.max_robots} robots (--max-robots)")
        keys = Keys(self.namespace, robot)
        out = RobotOutput(keys, self._make_publisher(keys), self._make_history(keys))
        with self._lock:
            return self._outputs.setdefault(robot, out)

    def robots(self) -> list[str]:
        """The robots with outputs, in the order they got them."""
        with self._lock:
            return list(self._outputs)

    def matching(self, key_expr: str) -> list[RobotOutput]:
        """The outputs whose ``groups/<robot>`` key intersects ``key_expr`` (e.g. ``groups/**``)."""
        import zenoh

        wanted = zenoh.KeyExpr(key_expr)
        with self._lock:
            outputs = list(self._outputs.values())
        return [out for out in outputs if wanted.intersects(zenoh.KeyExpr(out.keys.groups))]

    def answer(self, query: Any, robot: str | None = None) -> None:
        """Reply to a groups query: the ``last=N`` most recent payloads of ``robot`` (a listed
        robot's own queryable), or of every robot whose key the query names (the ``groups/*``
        queryable of a grouper serving every robot). A ``reply_err`` says why there is nothing."""
        try:
            n = parse_query(query.parameters, self.history_capacity)
        except QueryError as exc:
            query.reply_err(str(exc))
            return
        outputs = [self.get(robot)] if robot is not None else self.matching(str(query.key_expr))
        replies = [(out.keys.groups, data) for out in outputs for data in out.history.last(n)]
        if not replies:
            query.reply_err(f"no groups yet: nothing received on {self._inputs_named(robot, str(query.key_expr))}")
            return
        for key, data in replies:
            query.reply(key, data, encoding=ENCODINGS[groups.SCHEMA])

    def _inputs_named(self, robot: str | None, key_expr: str) -> str:
        """The people key(s) a query's answer would come from, for the error text."""
        if robot is None:
            parts = key_expr.split("/")
            if len(parts) == 2 and "*" not in parts[1] and "$" not in parts[1]:
                robot = parts[1]
        return f"{self.namespace}/{robot}/people" if robot is not None else EveryRobotKeys(self.namespace).people
