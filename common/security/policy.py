"""The router's access-control policy: which role may send or receive which message on which key.

Zenoh's access control (1.x ``access_control`` config) filters each message at the router, on the
way in from a client (``ingress``) and on the way out to it (``egress``), by the client's user name
and its certificate's common name (both must match a role: a stolen password without the role's
certificate gets nothing, and vice versa). The default is deny, so a role gets only what is listed
here:

========  ===========================================================================================
robot     publish camera, detections, people and its services' stats; subscribe to camera and
          detections; serve ``info/detector|orientation|ros-camera``; declare their ``alive``; publish
          and subscribe to the bridged ROS 2 camera topics ``camera/**`` (zenoh-bridge-ros2dds with
          the robot's folder in, the ROS 2 camera input out)
grouper   subscribe to people; publish and serve ``groups/**``; publish the ROS 2 output adapter's
          ``ros/**`` (services/ros_bridge runs beside the grouper); their stats, info and liveliness
viewer    subscribe to and query ``groups/**``, ``info`` and ``stats``; subscribe to ``ros/**`` (RViz or
          Foxglove through a bridge); watch the liveliness tokens
========  ===========================================================================================

Every role also has the viewer's rights, so ``python -m common.health`` and ``python -m
services.grouper query`` work with any role's folder. Rule key expressions are per namespace and
match every robot id (``<ns>/*/...``); a message on a key no rule includes (``**``, another
namespace) is denied.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from common.keys import GROUPS_PREFIX, check_chunk
from common.security.roles import GROUPER, ROBOT, VIEWER

# The ROS 2 output adapter's default prefix is ``ros/<robot>`` (services/ros_bridge/step.py); a deployment
# that moves it with --ros-prefix must grant its own prefix here.
ROS_OUTPUT = "ros/**"
LAPTOP_SERVICES = ("grouper", "ros_bridge")
# The ROS 2 camera input's default keys are a RealSense driver's topics as the bridge names them,
# ``camera/camera/...`` (services/sources/cli/ros_camera.py); other topics must be granted here.
ROS_CAMERA_INPUT = "camera/**"
ROBOT_SERVICES = ("detector", "orientation", "ros-camera")

# (message, flow) pairs of each kind of right; a subscriber's data arrives as egress put/delete,
# a publisher learns of matching subscribers through egress declare_subscriber, and so on.
WRITE = (("put", "ingress"), ("delete", "ingress"), ("declare_subscriber", "egress"))
READ = (("declare_subscriber", "ingress"), ("put", "egress"), ("delete", "egress"))
SERVE = (("declare_queryable", "ingress"), ("reply", "ingress"))
# a queryable receives a query only if a rule includes the query's key expression, and queries use
# wildcards (``<ns>/<robot>/info/*``): the queries a role may receive are granted separately
ANSWER = (("query", "egress"),)
ASK = (("query", "ingress"), ("reply", "egress"), ("declare_queryable", "egress"))
TOKEN = (("liveliness_token", "ingress"),)
WATCH = (
    ("declare_liveliness_subscriber", "ingress"),
    ("liveliness_query", "ingress"),
    ("liveliness_token", "egress"),
    ("reply", "egress"),
)
RIGHTS = {"write": WRITE, "read": READ, "serve": SERVE, "answer": ANSWER, "ask": ASK, "token": TOKEN, "watch": WATCH}


@dataclass(frozen=True)
class Grant:
    right: str
    key_exprs: tuple[str, ...]


def role_grants(namespace: str) -> dict[str, tuple[Grant, ...]]:
    """What each client role may do, as rights on key expressions of ``namespace``."""
    ns = check_chunk(namespace, "namespace")
    groups = f"{GROUPS_PREFIX}/**"
    viewer = (
        Grant("read", (groups, ROS_OUTPUT, f"{ns}/*/stats/*")),
        Grant("ask", (groups, f"{ns}/*/info/*")),
        Grant("watch", (f"{ns}/*/alive/*",)),
    )
    return {
        VIEWER: viewer,
        ROBOT: (
            *viewer,
            Grant(
                "write",
                (
                    f"{ns}/*/camera/**",
                    f"{ns}/*/detections",
                    f"{ns}/*/people",
                    ROS_CAMERA_INPUT,
                    *(f"{ns}/*/stats/{s}" for s in ROBOT_SERVICES),
                ),
            ),
            Grant("read", (f"{ns}/*/camera/**", f"{ns}/*/detections", ROS_CAMERA_INPUT)),
            Grant("serve", tuple(f"{ns}/*/info/{s}" for s in ROBOT_SERVICES)),
            Grant("answer", (f"{ns}/*/info/*",)),
            Grant("token", tuple(f"{ns}/*/alive/{s}" for s in ROBOT_SERVICES)),
        ),
        GROUPER: (
            *viewer,
            Grant("read", (f"{ns}/*/people",)),
            Grant("write", (groups, ROS_OUTPUT, *(f"{ns}/*/stats/{s}" for s in LAPTOP_SERVICES))),
            Grant("serve", (groups, *(f"{ns}/*/info/{s}" for s in LAPTOP_SERVICES))),
            Grant("answer", (groups, f"{ns}/*/info/*")),
            Grant("token", tuple(f"{ns}/*/alive/{s}" for s in LAPTOP_SERVICES)),
        ),
    }


def access_control(namespace: str) -> dict[str, Any]:
    """The ``access_control`` section of the router's Zenoh config."""
    rules: list[dict[str, Any]] = []
    subjects: list[dict[str, Any]] = []
    policies: list[dict[str, Any]] = []
    for role, grants in role_grants(namespace).items():
        subjects.append({"id": role, "usernames": [role], "cert_common_names": [role]})
        rule_ids = []
        for n, grant in enumerate(grants):
            by_flow: dict[str, list[str]] = {}
            for message, flow in RIGHTS[grant.right]:
                by_flow.setdefault(flow, []).append(message)
            for flow, messages in by_flow.items():
                rule_id = f"{role}-{n}-{grant.right}-{flow}"
                rules.append(
                    {
                        "id": rule_id,
                        "permission": "allow",
                        "flows": [flow],
                        "messages": messages,
                        "key_exprs": list(grant.key_exprs),
                    }
                )
                rule_ids.append(rule_id)
        policies.append({"id": f"{role}-policy", "rules": rule_ids, "subjects": [role]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies}
