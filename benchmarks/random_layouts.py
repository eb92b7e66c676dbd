"""Random top-down F-formation layouts of any size, for timing and scaling checks (no camera, no rendering)."""

from __future__ import annotations

import math

import numpy as np

from common.scene import Frame, Person


def random_scene(rng: np.random.Generator, n: int, name: str = "bench") -> Frame:
    """n people: about 70 % in F-formations of 2–5, the rest alone; density ~0.25 people / m²."""
    side = math.sqrt(n / 0.25)
    people, groups, k = [], [], 0
    while k < n:
        size = 1 if rng.random() < 0.3 else int(rng.integers(2, 6))
        size = min(size, n - k)
        cx, cy = rng.uniform(0, side, 2)
        radius = rng.uniform(0.6, 1.0)
        start = rng.uniform(-math.pi, math.pi)
        members = []
        for m in range(size):
            if size == 1:
                x, y, theta = cx, cy, rng.uniform(-math.pi, math.pi)
            else:
                a = start + 2 * math.pi * m / size + rng.normal(0, 0.2)
                x, y = cx + radius * math.cos(a), cy + radius * math.sin(a)
                theta = math.atan2(cy - y, cx - x) + rng.normal(0, math.radians(20))
            pid = f"p{k}"
            people.append(Person(pid, float(x), float(y), float(math.remainder(theta, 2 * math.pi))))
            members.append(pid)
            k += 1
        if size >= 2:
            groups.append(tuple(members))
    return Frame(name, tuple(people), tuple(groups))
