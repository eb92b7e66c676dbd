"""The grouper service: ``<ns>/<robot>/people`` in, ``groups/<robot>`` out (published and queryable).

A thin runner around ``GrouperStep``: latest-only input, so a slow method skips frames instead of
lagging; every result is published and kept in a short history that queries on ``groups/<robot>``
read (``?last=N``). Accepts ``people`` payloads from the orientation service or from any external
tracker (third-person mode, e.g. the dataset replay tool).
"""

from __future__ import annotations

import importlib.util
import logging
from typing import Any

from common.keys import Keys
from common.messages import ENCODINGS, groups, people
from common.messages.groups import Groups
from common.messages.people import People
from common.runtime.service import ServiceRuntime
from common.runtime.step_loop import StepLoop
from common.runtime.zenoh_config import ZenohSettings
from common.scene import Frame, Person
from services.grouper.estimator import GroupEstimator
from services.grouper.history import GroupsHistory, QueryError, parse_query
from services.grouper.methods import make_method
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


def run_grouper(
    keys: Keys, settings: ZenohSettings, method: str, params: dict[str, Any], model: str | None = None, history_size: int = 100
) -> int:
    estimator = load_method(method, params, model)
    history = GroupsHistory(history_size)
    config = {
        "method": method,
        "model_path": model or "",
        "history": history_size,
        **{f"param.{k}": v for k, v in params.items()},
    }
    with ServiceRuntime("grouper", keys, settings, config, logger=log) as rt:
        step = GrouperStep(method, estimator, rt.incarnation)
        rt.subscribe(keys.people, capacity=3)  # only the newest valid one is processed
        pub = rt.publisher(keys.groups, groups.SCHEMA, "INTERACTIVE_HIGH")

        def answer(query: Any) -> None:
            try:
                n = parse_query(query.parameters, history.capacity)
            except QueryError as exc:
                query.reply_err(str(exc))
                return
            items = history.last(n)
            if not items:
                query.reply_err(f"no groups yet: nothing received on {keys.people}")
                return
            for data in items:
                query.reply(keys.groups, data, encoding=ENCODINGS[groups.SCHEMA])

        rt.serve_queries(keys.groups, answer)
        rt.ready({"id": step.model.model_id, "sha256": step.model.sha256, "method": method})
        last_groups: tuple[tuple[str, ...], ...] | None = None

        def publish(out: Groups) -> None:
            nonlocal last_groups
            data = groups.encode(out)
            history.add(data)  # before the put: whoever got the sample can already query it
            pub.put(data)
            if out.member_groups() != last_groups:
                last_groups = out.member_groups()
                log.debug("seq %d: groups %s", out.seq, last_groups)

        def explain(msg: People, exc: Exception) -> Exception:
            return RuntimeError(f"{method} failed on seq {msg.seq}: {exc}")

        # any Exception: a method failing on one odd frame must not stop the service
        StepLoop(rt, people.decode, step, publish, failures=(Exception,), explain=explain).run()
    return 0
