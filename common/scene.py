"""The scene model shared by every part of the system: people on a top-down plane and their groups.

A ``Frame`` is one moment: the people seen (position in metres, facing direction in radians,
counter-clockwise from +x, atan2 convention) and, when known, the ground-truth groups. Groups list
only groups of two or more; anybody not in a group is a singleton.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

Group = tuple[str, ...]


@dataclass(frozen=True)
class Person:
    """One person on the floor plane.

    Args:
        id: identifier, unique within its frame.
        x, y: position in metres (dataset or robot frame).
        theta: facing direction in radians, CCW from +x. For SALSA this is the head orientation.
        theta_body: body orientation where the source has one (SALSA), else ``None``.
        valid: the source's validity flag where it has one (SALSA poster session), else ``None``.
    """

    id: str
    x: float
    y: float
    theta: float
    theta_body: float | None = None
    valid: bool | None = None


@dataclass(frozen=True)
class Frame:
    """People seen at one moment, with their groups (ground truth or predicted)."""

    frame: str
    people: tuple[Person, ...]
    groups: tuple[Group, ...] = field(default_factory=tuple)

    @property
    def ids(self) -> list[str]:
        return [p.id for p in self.people]

    def __len__(self) -> int:
        return len(self.people)

    def positions(self) -> np.ndarray:
        """Positions, shape (n, 2), float64, metres."""
        return np.array([[p.x, p.y] for p in self.people], dtype=np.float64).reshape(-1, 2)

    def orientations(self) -> np.ndarray:
        """Facing directions, shape (n,), float64, radians."""
        return np.array([p.theta for p in self.people], dtype=np.float64)

    def labels(self) -> np.ndarray:
        """Group index per person, shape (n,), int64; each singleton gets its own fresh label."""
        index = {pid: i for i, pid in enumerate(self.ids)}
        out = np.full(len(self.people), -1, dtype=np.int64)
        for g, members in enumerate(self.groups):
            for pid in members:
                out[index[pid]] = g
        next_label = len(self.groups)
        for i in range(len(out)):
            if out[i] < 0:
                out[i] = next_label
                next_label += 1
        return out

    def same_group_matrix(self) -> np.ndarray:
        """Ground-truth pair labels, shape (n, n), bool; the diagonal is False."""
        labels = self.labels()
        same = labels[:, None] == labels[None, :]
        np.fill_diagonal(same, False)
        return same

    def with_groups(self, groups: Iterable[Sequence[str]]) -> Frame:
        """A copy whose groups are replaced; singletons (groups of one) are dropped."""
        return replace(self, groups=normalise_groups(groups))

    def with_orientation(self, source: str) -> Frame:
        """A copy whose ``theta`` is the head (``"head"``, as stored) or body (``"body"``) orientation."""
        if source == "head":
            return self
        if source != "body":
            raise ValueError(f"orientation source must be 'head' or 'body', got {source!r}")
        people = []
        for p in self.people:
            if p.theta_body is None:
                raise ValueError(f"frame {self.frame}: person {p.id} has no theta_body")
            people.append(replace(p, theta=p.theta_body))
        return replace(self, people=tuple(people))


def normalise_groups(groups: Iterable[Sequence[str]]) -> tuple[Group, ...]:
    """Groups as tuples of ids, groups of fewer than two people removed."""
    return tuple(tuple(str(m) for m in g) for g in groups if len(g) >= 2)


def groups_from_labels(ids: Sequence[str], labels: Sequence[int] | np.ndarray) -> tuple[Group, ...]:
    """Turn one label per person into groups of >= 2 (order: first appearance)."""
    members: dict[int, list[str]] = {}
    for pid, lab in zip(ids, labels):
        members.setdefault(int(lab), []).append(pid)
    return tuple(tuple(m) for m in members.values() if len(m) >= 2)
