"""Liveliness and info of a service for the further robots it serves.

``ServiceRuntime`` declares one liveliness token and one info queryable, under its own keys: for a
grouper serving a list of robots those are the first robot's (for every robot, ``<ns>/*/...``, which
a health check of any robot intersects). ``RobotPresence`` declares the same for each further listed
robot, so ``python -m common.health --robot b`` sees the grouper alive and reads its info (robot
``b``, same counters and config) exactly as for a grouper of robot b alone. Declared once the
runtime is ready (model loaded), undeclared before the session closes.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

from common.keys import Keys
from common.messages import ENCODINGS, service_info
from common.runtime.service import ServiceRuntime


class RobotPresence:
    def __init__(self, runtime: ServiceRuntime, robots: Sequence[str]) -> None:
        self.runtime = runtime
        self.robots = tuple(robots)
        self._tokens: list[Any] = []

    def __enter__(self) -> RobotPresence:
        rt = self.runtime
        if rt.session is None:
            raise RuntimeError(f"{rt.name}: declare RobotPresence inside the runtime's `with` block, after ready()")
        for robot in self.robots:
            keys = Keys(rt.keys.namespace, robot)
            rt.serve_queries(keys.info(rt.name), self._info_answer(keys))
            self._tokens.append(rt.session.liveliness().declare_token(keys.alive(rt.name)))
        return self

    def __exit__(self, *exc: object) -> None:
        for token in self._tokens:
            token.undeclare()
        self._tokens.clear()

    def _info_answer(self, keys: Keys) -> Any:
        def answer(query: Any) -> None:
            info = dataclasses.replace(self.runtime.info_payload(), robot=keys.robot)
            query.reply(keys.info(self.runtime.name), service_info.encode(info), encoding=ENCODINGS[service_info.SCHEMA])

        return answer
