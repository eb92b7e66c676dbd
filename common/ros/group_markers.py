"""One groups payload drawn as a ``visualization_msgs/MarkerArray`` for RViz or Foxglove.

The array starts with one ``DELETEALL`` marker (empty ``ns``: RViz then clears every namespace of
the display), so people and groups that left the frame vanish; then, per person, a cylinder (ns
``people``), a facing arrow (``facing``) and a text label with the person id (``person_ids``); per
group, a circle on the floor round its members (``groups``, a ``LINE_STRIP``) and a label with the
group id (``group_ids``). Tentative groups are drawn faint and labelled ``<id>?``.

Marker ids are stable per track: a hash of the track id (CRC-32, the same in every process), moved to
the next free id in the rare frame where two ids collide. Colours are stable per group id: the
product's palette (common/group_colours.py, as in the PNG viewer and the live page), grey for people
in no group.
Every marker's header is the payload's (capture stamp, coordinates' frame); lifetime 0 (until the
next frame's ``DELETEALL``).
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from common.group_colours import GREY, group_colour
from common.messages.groups import GroupEntry, Groups
from common.messages.people import PersonEntry
from common.ros.geometry import point, pose
from common.ros.types import header, message_class, ros_duration

PEOPLE_NS = "people"
FACING_NS = "facing"
PERSON_IDS_NS = "person_ids"
GROUPS_NS = "groups"
GROUP_IDS_NS = "group_ids"

# sizes in metres: a person as a standing cylinder, the arrow at chest height so it shows from above
PERSON_DIAMETER_M = 0.35
PERSON_HEIGHT_M = 1.7
ARROW_LENGTH_M = 0.6
ARROW_HEIGHT_M = 1.2
LABEL_HEIGHT_M = 1.95
TEXT_SIZE_M = 0.25
CIRCLE_MARGIN_M = 0.4  # the circle passes this far outside the member farthest from the centre
CIRCLE_SEGMENTS = 36
CIRCLE_WIDTH_M = 0.05
CIRCLE_HEIGHT_M = 0.02  # just above the floor, so a floor grid does not hide it
TENTATIVE_ALPHA = 0.35
MAX_MARKER_ID = 2**31 - 1  # Marker.id is an int32


def stable_marker_ids(track_ids: Iterable[str]) -> dict[str, int]:
    """``{track id: marker id}``: CRC-32 of the id (non-negative int32), the next free id on a
    collision (ids handled in sorted order, so the result does not depend on the payload's order)."""
    taken: set[int] = set()
    out: dict[str, int] = {}
    for tid in sorted(set(track_ids)):
        mid = zlib.crc32(tid.encode()) & MAX_MARKER_ID
        while mid in taken:
            mid = (mid + 1) & MAX_MARKER_ID
        taken.add(mid)
        out[tid] = mid
    return out


def colour(rgb: tuple[int, int, int], alpha: float = 1.0) -> Any:
    r, g, b = rgb
    return message_class("std_msgs/msg/ColorRGBA")(r=r / 255.0, g=g / 255.0, b=b / 255.0, a=float(alpha))


def _vector(x: float, y: float, z: float) -> Any:
    return message_class("geometry_msgs/msg/Vector3")(x=float(x), y=float(y), z=float(z))


def marker(
    head: Any,
    ns: str,
    mid: int,
    kind: int,
    at: Any,
    scale: Any,
    rgba: Any,
    action: int = 0,
    points: Sequence[Any] = (),
    text: str = "",
) -> Any:
    """A ``visualization_msgs/Marker`` with every field set (the texture and mesh ones empty)."""
    return message_class("visualization_msgs/msg/Marker")(
        header=head,
        ns=ns,
        id=int(mid),
        type=int(kind),
        action=int(action),
        pose=at,
        scale=scale,
        color=rgba,
        lifetime=ros_duration(0),
        frame_locked=False,
        points=list(points),
        colors=[],
        texture_resource="",
        texture=message_class("sensor_msgs/msg/CompressedImage")(header=head, format="", data=np.zeros(0, dtype=np.uint8)),
        uv_coordinates=[],
        text=text,
        mesh_resource="",
        mesh_file=message_class("visualization_msgs/msg/MeshFile")(filename="", data=np.zeros(0, dtype=np.uint8)),
        mesh_use_embedded_materials=False,
    )


def person_colours(groups: Groups) -> dict[str, tuple[int, int, int]]:
    """Each person's colour: their confirmed group's, else grey."""
    colours = {p.id: GREY for p in groups.people}
    for g in groups.groups:
        for pid in g.members:
            colours[pid] = group_colour(g.id)
    return colours


def circle_radius(group: GroupEntry, positions: dict[str, tuple[float, float]]) -> float:
    cx, cy = group.center
    far = max((math.hypot(positions[m][0] - cx, positions[m][1] - cy) for m in group.members if m in positions), default=0.0)
    return far + CIRCLE_MARGIN_M


def _person_markers(head: Any, person: PersonEntry, mid: int, rgb: tuple[int, int, int]) -> list[Any]:
    M = message_class("visualization_msgs/msg/Marker")
    return [
        marker(
            head,
            PEOPLE_NS,
            mid,
            M.CYLINDER,
            pose(person.x, person.y, PERSON_HEIGHT_M / 2),
            _vector(PERSON_DIAMETER_M, PERSON_DIAMETER_M, PERSON_HEIGHT_M),
            colour(rgb, 0.8),
        ),
        marker(
            head,
            FACING_NS,
            mid,
            M.ARROW,
            pose(person.x, person.y, ARROW_HEIGHT_M, person.theta),
            _vector(ARROW_LENGTH_M, 0.06, 0.12),  # length, shaft and head diameters
            colour(rgb),
        ),
        marker(
            head,
            PERSON_IDS_NS,
            mid,
            M.TEXT_VIEW_FACING,
            pose(person.x, person.y, LABEL_HEIGHT_M),
            _vector(0.0, 0.0, TEXT_SIZE_M),
            colour((255, 255, 255)),
            text=person.id,
        ),
    ]


def _group_markers(head: Any, group: GroupEntry, mid: int, radius: float, tentative: bool) -> list[Any]:
    M = message_class("visualization_msgs/msg/Marker")
    cx, cy = group.center
    alpha = TENTATIVE_ALPHA if tentative else 1.0
    rgb = group_colour(group.id)
    ring = [
        point(
            cx + radius * math.cos(2 * math.pi * k / CIRCLE_SEGMENTS),
            cy + radius * math.sin(2 * math.pi * k / CIRCLE_SEGMENTS),
            CIRCLE_HEIGHT_M,
        )
        for k in range(CIRCLE_SEGMENTS + 1)  # the last point closes the circle
    ]
    return [
        marker(
            head, GROUPS_NS, mid, M.LINE_STRIP, pose(0.0, 0.0), _vector(CIRCLE_WIDTH_M, 0.0, 0.0), colour(rgb, alpha), points=ring
        ),
        marker(
            head,
            GROUP_IDS_NS,
            mid,
            M.TEXT_VIEW_FACING,
            pose(cx, cy, LABEL_HEIGHT_M + 0.3),
            _vector(0.0, 0.0, TEXT_SIZE_M * 1.2),
            colour(rgb, alpha),
            text=f"{group.id}?" if tentative else group.id,
        ),
    ]


def marker_array(groups: Groups, frame_id: str) -> Any:
    """``visualization_msgs/MarkerArray`` of the payload: DELETEALL, then 3 markers per person, then
    2 per group (confirmed, then tentative), all in ``frame_id`` at the capture stamp."""
    M = message_class("visualization_msgs/msg/Marker")
    head = header(groups.stamp_ns, frame_id)
    markers = [marker(head, "", 0, M.CUBE, pose(0.0, 0.0), _vector(1.0, 1.0, 1.0), colour(GREY, 0.0), action=M.DELETEALL)]
    person_ids = stable_marker_ids(p.id for p in groups.people)
    colours = person_colours(groups)
    for person in groups.people:
        markers += _person_markers(head, person, person_ids[person.id], colours[person.id])
    everything = (*groups.groups, *groups.tentative)
    group_ids = stable_marker_ids(g.id for g in everything)
    positions = {p.id: (p.x, p.y) for p in groups.people}
    for tentative, entries in ((False, groups.groups), (True, groups.tentative)):
        for group in entries:
            markers += _group_markers(head, group, group_ids[group.id], circle_radius(group, positions), tentative)
    return message_class("visualization_msgs/msg/MarkerArray")(markers=markers)
