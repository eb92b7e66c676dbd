"""The ROS 2 output adapter as a service: ``groups/<robot>`` in, CDR samples under ``ros/<robot>/`` out.

A thin runner around ``RosBridgeStep`` (step.py), like the grouper's: one latest-only queue per robot
(``KeyedInbox``), so one robot's burst drops only its own older payloads; the newest valid payload of
a robot is converted and each of its CDR samples put on its key (publishers.py). A payload that does
not decode or claims another robot than its key's is rejected (counted, warned, rate-limited) and the
service carries on. Liveliness, info and stats are ``ServiceRuntime``'s, as service ``ros_bridge``:
for every robot under ``<ns>/*/``, for a list under each listed robot (``RobotPresence``).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

from common.keys import EveryRobotKeys, Keys, RobotSelection
from common.messages.groups import Groups
from common.ros.group_messages import TOPIC_TYPES
from common.runtime.keyed_inbox import DEFAULT_MAX_KEYS, KeyedInbox
from common.runtime.robot_presence import RobotPresence
from common.runtime.service import ServiceRuntime
from common.runtime.standby import await_activation
from common.runtime.step_loop import StepLoop
from common.runtime.zenoh_config import ZenohSettings
from services.ros_bridge.publishers import CdrPublishers
from services.ros_bridge.step import RosBridgeStep, RosOutput, decode_payload

log = logging.getLogger("growl.ros_bridge")
SERVICE = "ros_bridge"
LATEST_OF = 3  # payloads queued per robot; only the newest valid one is converted


def run_ros_bridge(
    namespace: str,
    settings: ZenohSettings,
    robots: RobotSelection,
    prefix: str,
    frame_names: Mapping[str, str],
    max_robots: int = DEFAULT_MAX_KEYS,
) -> int:
    """Serve ``robots`` until a signal."""
    step = RosBridgeStep(prefix, dict(frame_names))
    await_activation(SERVICE, log)  # only under a supervisor's --standby
    config: dict[str, Any] = {
        "robots": robots.spec,
        "ros_prefix": prefix,
        "frame_names": ",".join(f"{k}={v}" for k, v in sorted(frame_names.items())),
        "max_robots": max_robots,
        "topics": ",".join(TOPIC_TYPES),
    }
    own_keys = EveryRobotKeys(namespace) if robots.every else Keys(namespace, robots.robots[0])
    with ServiceRuntime(SERVICE, own_keys, settings, config, logger=log) as rt:
        inbox = KeyedInbox(
            on_receive=lambda: rt.count("received"),
            on_drop=lambda: rt.count("dropped"),
            on_refused=lambda item, why: rt.reject(item, ValueError(why)),
            max_keys=max_robots,
        )
        rt.inbox = inbox
        assert rt.session is not None  # opened by __enter__
        publishers = CdrPublishers(rt.session, max_keys=max_robots * len(TOPIC_TYPES))
        for key in [own_keys.groups] if robots.every else [Keys(namespace, r).groups for r in robots.robots]:
            rt.subscribe(key, capacity=LATEST_OF)
        rt.ready({"id": "ros_bridge", "sha256": ""})

        def decode(data: bytes) -> Groups:
            return decode_payload(data, inbox.last_key or "")

        def convert(msg: Groups, received_ns: int) -> list[RosOutput]:
            return step.outputs(msg)

        def publish(outputs: list[RosOutput]) -> None:
            for out in outputs:
                publishers.put(out.key, out.encoding, out.data)

        try:
            with RobotPresence(rt, robots.robots[1:]):
                StepLoop(rt, decode, convert, publish).run()
        finally:
            publishers.undeclare()
    return 0
