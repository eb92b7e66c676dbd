"""Synthetic top-down scenes of conversational groups (F-formations), as training frames for GROWL.

A group is drawn around an empty o-space centre: its members stand on a ring around it and face it,
with per-scene heading noise. Two-person groups come as vis-a-vis, L-shape or V-shape; larger ones
on a full ring or an open arc (a group that leaves one side open). Around the groups stand people
who are alone: some face a group from outside it (onlookers, the hard negatives of a real room),
the rest face anywhere. A quarter of the scenes snap every heading to 90 or 45 degrees, as coarse
annotations do (CoffeeBreak's head angles come in four values).

Every range is a field of ``FormationSampler``, set once from what conversational groups look like
(Kendon's F-formation; the spacing of the shared datasets' groups), never fitted to an evaluation.
The frames are meant for ``evaluate --auxiliary`` and ``train`` beside real data: in docs/RESULTS.md
(section ``growl-synthetic``) they help GROWL transfer to datasets it has never seen and cost a little
where real training frames of the test venue exist.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from common.angles import wrap_angle
from common.scene import Frame, Person


@dataclass(frozen=True)
class FormationSampler:
    """Draws random scenes; ``frames(n, seed)`` is deterministic in ``seed``.

    Attributes:
        groups: (min, max) number of groups per scene.
        group_sizes: sizes drawn uniformly from this tuple (repeats weight a size).
        singles: (min, max) number of people standing alone.
        density: (min, max) people per square metre, which sets the room size.
        heading_noise_deg: (min, max) of the per-scene std of heading noise around facing the centre.
        ring_m: (min, max) radius of a group's ring before the per-member growth ``ring_per_member_m``.
        pair_gap_m: (min, max) distance between two people facing each other (vis-a-vis).
        open_arc: probability that a group of three or more stands on an open arc, not a full ring.
        onlookers: probability that a person alone faces a group from outside it.
        snap: probability that a scene's headings are snapped to 90 or 45 degrees.
        group_gap_m: minimum distance between two groups' centres, plus 0.15 m per member.
    """

    groups: tuple[int, int] = (1, 5)
    group_sizes: tuple[int, ...] = (2, 2, 2, 3, 3, 4, 5, 6)
    singles: tuple[int, int] = (0, 5)
    density: tuple[float, float] = (0.12, 0.45)
    heading_noise_deg: tuple[float, float] = (5.0, 35.0)
    ring_m: tuple[float, float] = (0.45, 0.75)
    ring_per_member_m: float = 0.08
    pair_gap_m: tuple[float, float] = (0.7, 1.6)
    open_arc: float = 0.4
    onlookers: float = 0.3
    snap: float = 0.25
    group_gap_m: float = 1.6

    def __post_init__(self) -> None:
        for name in ("groups", "singles", "density", "heading_noise_deg", "ring_m", "pair_gap_m"):
            lo, hi = getattr(self, name)
            if not 0 <= lo <= hi:
                raise ValueError(f"FormationSampler.{name} must be (min, max) with 0 <= min <= max, got {(lo, hi)}")
        if not self.group_sizes or min(self.group_sizes) < 2:
            raise ValueError(f"FormationSampler.group_sizes must list sizes >= 2, got {self.group_sizes}")
        if self.density[0] <= 0:
            raise ValueError(f"FormationSampler.density must be positive, got {self.density}")

    def frames(self, n: int, seed: int = 0, prefix: str = "synthetic") -> list[Frame]:
        """``n`` scenes named ``{prefix}_{k}``."""
        if n < 0:
            raise ValueError(f"number of synthetic frames must be >= 0, got {n}")
        rng = np.random.default_rng(seed)
        return [self.scene(rng, f"{prefix}_{k}") for k in range(n)]

    def scene(self, rng: np.random.Generator, name: str) -> Frame:
        """One scene: groups first (each on free floor), then the people alone around them."""
        sizes = [int(rng.choice(self.group_sizes)) for _ in range(int(rng.integers(self.groups[0], self.groups[1] + 1)))]
        n_single = int(rng.integers(self.singles[0], self.singles[1] + 1))
        side = math.sqrt(max(sum(sizes) + n_single, 1) / rng.uniform(*self.density))
        noise = math.radians(rng.uniform(*self.heading_noise_deg))
        people: list[Person] = []
        groups: list[tuple[str, ...]] = []
        centres: list[np.ndarray] = []
        taken: list[np.ndarray] = []

        def add(xy: np.ndarray, theta: float) -> str:
            pid = f"{name}_p{len(people)}"
            people.append(Person(pid, float(xy[0]), float(xy[1]), float(wrap_angle(theta))))
            taken.append(xy)
            return pid

        for size in sizes:
            centre = _free_spot(rng, (0.0, side), [(centres, self.group_gap_m + 0.15 * size)])
            offsets, facing = self._formation(rng, size)
            groups.append(tuple(add(centre + o, f + rng.normal(0.0, noise)) for o, f in zip(offsets, facing)))
            centres.append(centre)
        for _ in range(n_single):
            spot = _free_spot(rng, (-1.0, side + 1.0), [(taken, 0.6), (centres, 1.0)])
            if centres and rng.random() < self.onlookers:
                c = centres[int(rng.integers(len(centres)))]
                theta = math.atan2(c[1] - spot[1], c[0] - spot[0]) + rng.normal(0.0, 0.3)
            else:
                theta = rng.uniform(-math.pi, math.pi)
            add(spot, theta)
        if rng.random() < self.snap:
            step = math.pi / (2 if rng.random() < 0.5 else 4)
            people = [Person(p.id, p.x, p.y, float(wrap_angle(round(p.theta / step) * step))) for p in people]
        return Frame(name, tuple(people), tuple(groups))

    def _formation(self, rng: np.random.Generator, size: int) -> tuple[np.ndarray, np.ndarray]:
        """Member offsets from the o-space centre ``(size, 2)`` and the headings that face it ``(size,)``."""
        if size == 2 and rng.random() < 0.5:
            shape = int(rng.integers(3))
            if shape == 0:  # vis-a-vis
                angles, radius = np.array([0.0, math.pi]), rng.uniform(*self.pair_gap_m) / 2
            elif shape == 1:  # L-shape
                angles, radius = np.array([0.0, math.pi / 2 + rng.normal(0.0, 0.2)]), rng.uniform(*self.ring_m)
            else:  # V-shape, almost side by side
                angles, radius = np.array([-0.5, 0.5]), rng.uniform(*self.ring_m)
            angles = angles + rng.uniform(-math.pi, math.pi)
        else:
            radius = rng.uniform(*self.ring_m) + self.ring_per_member_m * size
            start = rng.uniform(-math.pi, math.pi)
            open_arc = rng.random() < self.open_arc
            step = rng.uniform(0.8 * math.pi, 1.5 * math.pi) / (size - 1) if open_arc else 2 * math.pi / size
            angles = start + step * np.arange(size) + rng.normal(0.0, 0.15, size)
        radii = radius * (1.0 + rng.normal(0.0, 0.12, len(angles)))
        offsets = np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1)
        return offsets, angles + math.pi


def _free_spot(
    rng: np.random.Generator, bounds: tuple[float, float], keep_away: list[tuple[list[np.ndarray], float]], tries: int = 50
) -> np.ndarray:
    """A uniform point in the square ``bounds`` farther than ``gap`` from every point of each
    ``(points, gap)`` in ``keep_away``; after ``tries`` misses, the last draw, so a crowded scene still
    gets its people rather than looping."""
    for _ in range(tries):
        xy = rng.uniform(bounds[0], bounds[1], 2)
        if all(np.hypot(*(xy - o)) > gap for points, gap in keep_away for o in points):
            return xy
    return xy
