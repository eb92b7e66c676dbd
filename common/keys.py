"""Zenoh key expressions of the system, namespaced per robot, defined once.

::

    <ns>/<robot>/camera/rgbd          growl.camera_frame   camera source -> detector, orientation
    <ns>/<robot>/detections           growl.detections     detector -> orientation
    <ns>/<robot>/people               growl.people         orientation or any tracker -> grouper
    groups/<robot>                    growl.groups         grouper -> anyone (pub/sub and queryable)
    <ns>/<robot>/alive/<service>      liveliness token, declared once the service's model is loaded
    <ns>/<robot>/info/<service>       queryable answering growl.service_info
    <ns>/<robot>/stats/<service>      growl.service_info published once a second

``groups/`` is top level because other robot software queries ``groups/**``; everything else lives
under ``<ns>/<robot>/`` so a test or a second deployment isolates itself by changing ``<ns>``.
Defaults: namespace ``growl``, robot ``robot`` (env ``GROWL_NS``, ``GROWL_ROBOT``).

A grouper may serve many robots (``--robot '*'`` or ``--robot a,b,c``): :class:`RobotSelection` says
which, and :class:`EveryRobotKeys` is the key set of "every robot" (the ``<robot>`` chunk is ``*``), for
the subscription, the queryable and the presence of a service that serves them all.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

DEFAULT_NAMESPACE = "growl"
DEFAULT_ROBOT = "robot"
SERVICES = ("detector", "orientation", "grouper")
GROUPS_PREFIX = "groups"

# one key chunk: no '/', no wildcard or selector characters, no verbatim '@' prefix
_CHUNK = re.compile(r"^[A-Za-z0-9_.\-]+$")


def check_chunk(value: str, what: str) -> str:
    """``value`` if it is usable as one key chunk, else ``ValueError`` saying why."""
    if not isinstance(value, str) or not value:
        raise ValueError(f"{what} must be a non-empty string, got {value!r}")
    if not _CHUNK.match(value):
        raise ValueError(
            f"{what} {value!r} may only contain letters, digits, '_', '-' and '.' (no '/', '*', '$', '?', '#', '@' or spaces)"
        )
    return value


@dataclass(frozen=True)
class Keys:
    """All keys of one robot in one namespace."""

    namespace: str = DEFAULT_NAMESPACE
    robot: str = DEFAULT_ROBOT

    def __post_init__(self) -> None:
        check_chunk(self.namespace, "namespace")
        check_chunk(self.robot, "robot id")

    @property
    def base(self) -> str:
        return f"{self.namespace}/{self.robot}"

    @property
    def camera_frame(self) -> str:
        return f"{self.base}/camera/rgbd"

    @property
    def detections(self) -> str:
        return f"{self.base}/detections"

    @property
    def people(self) -> str:
        return f"{self.base}/people"

    @property
    def groups(self) -> str:
        return f"{GROUPS_PREFIX}/{self.robot}"

    def alive(self, service: str) -> str:
        return f"{self.base}/alive/{check_chunk(service, 'service name')}"

    @property
    def alive_all(self) -> str:
        return f"{self.base}/alive/*"

    def info(self, service: str) -> str:
        return f"{self.base}/info/{check_chunk(service, 'service name')}"

    @property
    def info_all(self) -> str:
        return f"{self.base}/info/*"

    def stats(self, service: str) -> str:
        return f"{self.base}/stats/{check_chunk(service, 'service name')}"


ALL_GROUPS = f"{GROUPS_PREFIX}/**"


def service_from_key(key: str) -> str:
    """The last chunk of an alive/info/stats key: the service name."""
    return str(key).rsplit("/", 1)[-1]


ANY_ROBOT = "*"


def robot_of_key(key: str) -> str:
    """The ``<robot>`` chunk of a concrete ``<ns>/<robot>/...`` or ``groups/<robot>`` key."""
    parts = str(key).split("/")
    if len(parts) < 2 or not parts[1]:
        raise ValueError(f"key {key!r} has no robot chunk (expected <ns>/<robot>/... or groups/<robot>)")
    return parts[1]


@dataclass(frozen=True)
class RobotSelection:
    """Which robots one service process serves: ``robots`` in order, or every robot when empty.

    Parsed from ``--robot``: ``*`` means every robot; ``a,b,c`` a list of ids (each a key chunk, no
    duplicates); a single id is today's one-robot service."""

    robots: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for robot in self.robots:
            check_chunk(robot, "robot id")
        if len(set(self.robots)) != len(self.robots):
            raise ValueError(f"robot ids repeat in {','.join(self.robots)!r}")

    @classmethod
    def parse(cls, spec: str) -> RobotSelection:
        if not isinstance(spec, str) or not spec.strip():
            raise ValueError(f"robot selection must be '*' or a comma list of robot ids, got {spec!r}")
        if spec.strip() == ANY_ROBOT:
            return cls(())
        return cls(tuple(part.strip() for part in spec.split(",")))

    @property
    def every(self) -> bool:
        return not self.robots

    @property
    def spec(self) -> str:
        return ANY_ROBOT if self.every else ",".join(self.robots)

    def includes(self, robot: str) -> bool:
        return self.every or robot in self.robots


@dataclass(frozen=True)
class EveryRobotKeys(Keys):
    """The keys of every robot in a namespace: ``<ns>/*/people``, ``groups/*``, ``<ns>/*/alive/<service>``...

    Key *expressions*, not keys: subscribe, declare queryables and liveliness tokens with them (a
    liveliness query for any one robot's ``alive/*`` sees the token), never put a robot's data on them."""

    robot: str = ANY_ROBOT

    def __post_init__(self) -> None:
        check_chunk(self.namespace, "namespace")
        if self.robot != ANY_ROBOT:
            raise ValueError(f"EveryRobotKeys is the key set of every robot ({ANY_ROBOT!r}), got robot {self.robot!r}")
