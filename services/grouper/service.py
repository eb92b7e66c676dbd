"""The grouper service: ``<ns>/<robot>/people`` in, ``groups/<robot>`` out (published and queryable).

A thin runner around ``GrouperStep``: latest-only input, so a slow method skips frames instead of
lagging; every result is published and kept in a short history that queries on ``groups/<robot>``
read (``?last=N``). Accepts ``people`` payloads from the orientation service or from any external
tracker (third-person mode, e.g. the dataset replay tool).

One process can serve many robots (``robots``: a list, or every robot in the namespace): one
latest-only queue per robot (``KeyedInbox``, served first come first served, so a busy robot drops
only its own frames), one publisher and history per robot (``RobotOutputs``), liveliness and info
for each listed robot (``RobotPresence``; for every robot one ``<ns>/*/...`` token and queryable).
A people payload whose ``robot`` is not the robot of its key is rejected, so one robot's frames
can never become another robot's groups (or its per-robot state in the step).
"""

from __future__ import annotations

import functools
import importlib.util
import logging
from collections.abc import Callable
from pathlib import Path
from typing import Any

from common.keys import EveryRobotKeys, Keys, RobotSelection, check_chunk, robot_of_key
from common.messages import MessageError, groups, people
from common.messages.groups import Groups
from common.messages.people import People
from common.runtime.keyed_inbox import DEFAULT_MAX_KEYS, KeyedInbox
from common.runtime.robot_presence import RobotPresence
from common.runtime.service import ServiceRuntime
from common.runtime.standby import await_activation
from common.runtime.step_loop import StepLoop
from common.runtime.zenoh_config import ZenohSettings
from common.scene import Frame, Person
from services.grouper.estimator import GroupEstimator
from services.grouper.history import GroupsHistory
from services.grouper.history_store import history_path, robot_history
from services.grouper.methods import make_method
from services.grouper.robot_outputs import RobotOutputs
from services.grouper.step_payload import GrouperStep

log = logging.getLogger("growl.grouper")


def default_method() -> str:
    """``growl`` (bundled model) when it is installed in this checkout, else the proximity baseline."""
    return "growl" if importlib.util.find_spec("services.grouper.growl.estimator") else "proximity"


def load_method(method: str, params: dict[str, Any], model: str | None) -> GroupEstimator:
    """Build the method and run it once on a tiny frame, so lazily loaded weights are in memory
    (and the model id known) before the service declares itself alive."""
    if model:
        params = {**params, "model": model}
    estimator = make_method(method, **params)
    warm = Frame("warm-up", (Person("a", 0.0, 0.0, 0.0), Person("b", 0.8, 0.0, 3.14), Person("c", 4.0, 4.0, 1.0)))
    estimator.predict_with_probabilities(warm)  # the one call GrouperStep makes per frame
    return estimator


def robot_checked_decode(inbox: KeyedInbox) -> Callable[[bytes], People]:
    """``people.decode`` that also refuses a payload whose ``robot`` differs from its key's robot."""

    def decode(data: bytes) -> People:
        msg = people.decode(data)
        key = inbox.last_key or ""
        robot = robot_of_key(key)
        try:
            check_chunk(robot, "robot id")
        except ValueError as exc:
            raise MessageError(f"{key}: {exc}") from None
        if msg.robot != robot:
            raise MessageError(f"growl.people.robot is {msg.robot[:64]!r} but the payload came on {key} (robot {robot!r})")
        return msg

    return decode


def saved_robots(history_dir: Path) -> list[str]:
    """The robots whose history files are in ``history_dir`` (for a grouper serving every robot,
    which otherwise would only reload a robot's history once that robot sends again)."""
    prefix, suffix = history_path(history_dir, "*").name.split("*")
    names = sorted(path.name for path in Path(history_dir).glob(f"{prefix}*{suffix}"))
    return [name[len(prefix) : len(name) - len(suffix)] for name in names]


def run_grouper(
    keys: Keys,
    settings: ZenohSettings,
    method: str,
    params: dict[str, Any],
    model: str | None = None,
    history_size: int = 100,
    robots: RobotSelection | None = None,
    max_robots: int = DEFAULT_MAX_KEYS,
    step_options: dict[str, Any] | None = None,  # GrouperStep's tracking / temporal settings (cli/serve.py)
    history_dir: Path | None = None,  # each robot's ?last=N history is kept there across restarts
) -> int:
    """Serve ``robots`` (default: ``keys.robot`` alone) in ``keys.namespace`` until a signal."""
    selection = robots or RobotSelection((keys.robot,))
    estimator = load_method(method, params, model)
    await_activation("grouper", log)  # a supervisor's warm spare waits here, loaded (standby.py)
    config: dict[str, Any] = {
        "method": method,
        "model_path": model or "",
        "history": history_size,
        "history_dir": str(history_dir or ""),
        "robots": selection.spec,
        "max_robots": max_robots,
        "robots_seen": "",  # rt.config["robots_seen"] is updated as robots appear (only a value changes)
        **{f"param.{k}": v for k, v in params.items()},
    }
    # the runtime's own token, info and stats: every robot's (<ns>/*/...) or the first listed robot's
    own_keys = EveryRobotKeys(keys.namespace) if selection.every else Keys(keys.namespace, selection.robots[0])
    with ServiceRuntime("grouper", own_keys, settings, config, logger=log) as rt:
        step = GrouperStep(method, estimator, rt.incarnation, **(step_options or {}))
        inbox = KeyedInbox(
            on_receive=lambda: rt.count("received"),
            on_drop=lambda: rt.count("dropped"),
            on_refused=lambda item, why: rt.reject(item, ValueError(why)),
            max_keys=max_robots,
        )
        rt.inbox = inbox  # one latest-only queue per robot instead of one for all

        def make_history(robot_keys: Keys) -> GroupsHistory:
            return robot_history(robot_keys.robot, history_size, history_dir, logger=log)

        def make_publisher(robot_keys: Keys) -> Any:
            return rt.publisher(robot_keys.groups, groups.SCHEMA, "INTERACTIVE_HIGH")

        outputs = RobotOutputs(keys.namespace, selection, make_publisher, make_history, history_size, max_robots)
        if selection.every and history_dir is not None:
            for robot in saved_robots(history_dir):  # ?last=N of every robot answers at once after a restart
                try:
                    outputs.get(robot)
                except ValueError as exc:
                    log.warning("history of robot %r in %s not loaded: %s", robot, history_dir, exc)
        if selection.every:
            rt.subscribe(own_keys.people, capacity=3)  # only the newest valid one per robot is processed
            rt.serve_queries(own_keys.groups, outputs.answer)
        for robot in selection.robots:
            robot_keys = Keys(keys.namespace, robot)
            rt.subscribe(robot_keys.people, capacity=3)
            rt.serve_queries(robot_keys.groups, functools.partial(outputs.answer, robot=robot))
        rt.ready({"id": step.model.model_id, "sha256": step.model.sha256, "method": method})

        def publish(out: Groups) -> None:
            known = len(outputs.robots())
            target = outputs.get(out.robot)
            if len(outputs.robots()) != known:
                rt.config["robots_seen"] = ",".join(outputs.robots())
                log.info("serving robot %s (%d robots)", out.robot, len(outputs.robots()))
            data = groups.encode(out)
            target.history.add(data)  # before the put: whoever got the sample can already query it
            target.publisher.put(data)
            if out.member_groups() != target.last_groups:
                target.last_groups = out.member_groups()
                log.debug("%s seq %d: groups %s", out.robot, out.seq, target.last_groups)

        def explain(msg: People, exc: Exception) -> Exception:
            return RuntimeError(f"{method} failed on {msg.robot} seq {msg.seq}: {exc}")

        rt.config["robots_seen"] = ",".join(outputs.robots())
        with RobotPresence(rt, selection.robots[1:]):
            # any Exception: a method failing on one odd frame must not stop the service
            StepLoop(rt, robot_checked_decode(inbox), step, publish, failures=(Exception,), explain=explain).run()
        for robot in outputs.robots():  # the newest results, for the next start (a kill -9 loses up to 1 s)
            outputs.get(robot).history.flush()
    return 0
