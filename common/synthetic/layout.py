"""Scene layouts: people standing in F-formation groups, alone, or walking; furniture and walls.

Positions and orientations are in the robot frame (``common.camera``): x forward, y left, metres;
``theta`` CCW from +x, the direction the body faces. Every random draw comes from the ``rng``
passed in, so a layout is a pure function of the generator's state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from common.camera import DEFAULT_CAMERA, CameraModel

Colour = tuple[int, int, int]


@dataclass(frozen=True)
class SceneActor:
    """One synthetic person: floor position, body orientation, group and appearance.

    ``group`` is the index of the person's F-formation, or ``None`` for singletons and walkers;
    ``o_space`` the centre of that formation's o-space (the circle its members stand on).
    Appearance: body height (m), width/depth scale factors, joint angles (radians: ``stride``
    thigh swing, ``arm_swing``, ``abduction``, ``elbow_bend``, ``lean`` of the torso, ``head_yaw``
    and ``head_pitch`` relative to the body), accessories, and RGB colours per material.
    ``coat`` (0 = none, up to ~1) adds a loose jacket or coat: a fuller torso that hangs over the
    hips and, the larger it is, down the thighs; ``bulk`` scales the thickness of arms and legs
    (clothing). The defaults (0, 1) give the plain mannequin; ``sample_appearance`` leaves them
    there, the orientation training crops randomise them.
    """

    id: str
    x: float
    y: float
    theta: float
    group: int | None = None
    o_space: tuple[float, float] | None = None
    walking: bool = False
    height_m: float = 1.75
    width_scale: float = 1.0
    depth_scale: float = 1.0
    stride: float = 0.0
    arm_swing: float = 0.0
    abduction: float = 0.08
    elbow_bend: float = 0.3
    lean: float = 0.0
    head_yaw: float = 0.0
    head_pitch: float = 0.0
    backpack: bool = False
    bag: bool = False
    skirt: bool = False
    belly: bool = False
    hair: bool = True
    long_sleeves: bool = True
    coat: float = 0.0
    bulk: float = 1.0
    colours: tuple[Colour, ...] = ((205, 160, 130), (40, 80, 160), (50, 50, 60), (30, 30, 30), (60, 40, 20), (120, 30, 30))


@dataclass(frozen=True)
class Box:
    """A furniture block or occluder: centre (x, y, z) and half sizes, yaw about z, RGB colour."""

    centre: tuple[float, float, float]
    half_size: tuple[float, float, float]
    yaw: float
    colour: Colour


@dataclass(frozen=True)
class Wall:
    """A vertical plane through floor point (x, y) with horizontal unit normal (nx, ny) pointing
    towards the camera."""

    point: tuple[float, float]
    normal: tuple[float, float]
    colour: Colour


@dataclass(frozen=True)
class Props:
    """Everything that is not a person."""

    boxes: tuple[Box, ...] = ()
    walls: tuple[Wall, ...] = ()
    floor_colour: Colour = (150, 140, 125)


def _colour(rng: np.random.Generator, lo: int = 20, hi: int = 230) -> Colour:
    return tuple(int(c) for c in rng.integers(lo, hi, size=3))  # type: ignore[return-value]


def sample_appearance(rng: np.random.Generator, walking: bool) -> dict:
    """Random build, pose and clothing (keyword arguments of ``SceneActor``)."""
    skin_tone = rng.uniform(0.35, 1.0)
    skin = (int(90 + 150 * skin_tone), int(60 + 120 * skin_tone), int(40 + 100 * skin_tone))
    stride = rng.uniform(-0.45, 0.45) if walking else rng.uniform(-0.06, 0.06)
    return {
        "walking": walking,
        "height_m": float(rng.uniform(1.5, 1.95)),
        "width_scale": float(rng.uniform(0.85, 1.2)),
        "depth_scale": float(rng.uniform(0.85, 1.25)),
        "stride": float(stride),
        "arm_swing": float(-stride * rng.uniform(0.5, 0.9) if walking else rng.uniform(-0.1, 0.1)),
        "abduction": float(rng.uniform(0.03, 0.25)),
        "elbow_bend": float(rng.uniform(0.05, 1.2)),
        "lean": float(rng.uniform(-0.04, 0.12)),
        "head_yaw": float(rng.uniform(-0.35, 0.35)),
        "head_pitch": float(rng.uniform(-0.15, 0.25)),
        "backpack": bool(rng.random() < 0.15),
        "bag": bool(rng.random() < 0.15),
        "skirt": bool(rng.random() < 0.15),
        "belly": bool(rng.random() < 0.2),
        "hair": bool(rng.random() < 0.8),
        "long_sleeves": bool(rng.random() < 0.6),
        "colours": (skin, _colour(rng), _colour(rng, 15, 160), _colour(rng, 10, 90), _colour(rng, 10, 120), _colour(rng)),
    }


def _in_view(camera: CameraModel, x: float, y: float, margin: float) -> bool:
    half_fov = math.atan((camera.width / 2) / camera.fx)
    return x > 0.5 and abs(math.atan2(y, x)) < half_fov - margin


def _free(placed: list[tuple[float, float]], x: float, y: float, gap: float) -> bool:
    return all((x - px) ** 2 + (y - py) ** 2 >= gap * gap for px, py in placed)


def sample_layout(
    rng: np.random.Generator,
    camera: CameraModel = DEFAULT_CAMERA,
    n_groups: tuple[int, int] = (1, 3),
    group_size: tuple[int, int] = (2, 4),
    n_singletons: tuple[int, int] = (0, 2),
    n_walkers: tuple[int, int] = (0, 2),
    distance: tuple[float, float] = (1.8, 6.0),
    min_gap: float = 0.55,
) -> list[SceneActor]:
    """People in F-formations (members on a circle round an o-space, facing its centre with a
    little noise; pairs vis-a-vis, L-shaped or side by side), singletons and walkers, all in the
    camera's field of view. Ranges are inclusive ``(low, high)``."""
    actors: list[SceneActor] = []
    placed: list[tuple[float, float]] = []

    def add(x: float, y: float, theta: float, group: int | None, walking: bool, centre=None) -> None:
        actors.append(
            SceneActor(
                id=f"p{len(actors)}",
                x=x,
                y=y,
                theta=float(math.remainder(theta, 2 * math.pi)),
                group=group,
                o_space=centre,
                **sample_appearance(rng, walking),
            )
        )
        placed.append((x, y))

    groups = int(rng.integers(n_groups[0], n_groups[1] + 1))
    for g in range(groups):
        k = int(rng.integers(group_size[0], group_size[1] + 1))
        for _attempt in range(40):
            radius = 0.42 + 0.1 * k + rng.uniform(0.0, 0.25)
            cx = rng.uniform(distance[0] + radius, distance[1] - radius * 0.5)
            half = math.atan((camera.width / 2) / camera.fx) - 0.12
            cy = rng.uniform(-1.0, 1.0) * max(0.0, cx * math.tan(half) - radius)
            if k == 2:
                spread = rng.uniform(math.radians(70), math.radians(180))
                start = rng.uniform(-math.pi, math.pi)
                angles = np.array([start, start + spread])
            else:
                start = rng.uniform(-math.pi, math.pi)
                gaps = rng.dirichlet(np.full(k, 6.0)) * 2 * math.pi
                # leave room for the o-space's open side sometimes (a semicircle arrangement)
                if rng.random() < 0.3:
                    gaps = gaps * 0.75
                angles = start + np.concatenate([[0.0], np.cumsum(gaps[:-1])])
            members = [(cx + radius * math.cos(a), cy + radius * math.sin(a)) for a in angles]
            ok = all(_in_view(camera, mx, my, 0.05) for mx, my in members)
            ok = ok and all(_free(placed, mx, my, min_gap + 0.5) for mx, my in members)
            ok = ok and all(
                (mx - nx) ** 2 + (my - ny) ** 2 >= min_gap**2 for i, (mx, my) in enumerate(members) for nx, ny in members[i + 1 :]
            )
            if ok:
                for (mx, my), a in zip(members, angles):
                    facing = a + math.pi + rng.normal(0.0, math.radians(10))
                    add(mx, my, facing, g, False, (float(cx), float(cy)))
                break

    def loner(walking: bool) -> None:
        for _attempt in range(40):
            x = rng.uniform(*distance)
            half = math.atan((camera.width / 2) / camera.fx) - 0.1
            y = rng.uniform(-1.0, 1.0) * x * math.tan(half)
            if _in_view(camera, x, y, 0.05) and _free(placed, x, y, 1.3):
                add(x, y, rng.uniform(-math.pi, math.pi), None, walking)
                return

    for _ in range(int(rng.integers(n_singletons[0], n_singletons[1] + 1))):
        loner(False)
    for _ in range(int(rng.integers(n_walkers[0], n_walkers[1] + 1))):
        loner(True)
    return actors


def sample_props(
    rng: np.random.Generator,
    actors: list[SceneActor],
    camera: CameraModel = DEFAULT_CAMERA,
    furniture: tuple[int, int] = (0, 2),
    walls: bool = True,
) -> Props:
    """A back wall (sometimes a side wall) behind everyone, plus low furniture (tables,
    benches, boxes) placed in free floor space, some of it in front of people's legs."""
    far = max([a.x for a in actors], default=3.0)
    wall_list: list[Wall] = []
    if walls:
        d = far + rng.uniform(0.8, 3.5)
        yaw = rng.uniform(-0.35, 0.35)
        wall_list.append(Wall((d * math.cos(yaw), d * math.sin(yaw)), (-math.cos(yaw), -math.sin(yaw)), _colour(rng, 120, 235)))
        if rng.random() < 0.4:
            side = 1.0 if rng.random() < 0.5 else -1.0
            ys = [a.y * side for a in actors]
            off = max(ys, default=1.0) + rng.uniform(1.0, 2.5)
            wall_list.append(Wall((0.0, side * off), (0.0, -side), _colour(rng, 100, 235)))
    boxes: list[Box] = []
    for _ in range(int(rng.integers(furniture[0], furniture[1] + 1))):
        for _attempt in range(30):
            x = rng.uniform(1.2, far + 1.0)
            half = math.atan((camera.width / 2) / camera.fx) - 0.05
            y = rng.uniform(-1.0, 1.0) * x * math.tan(half)
            hx, hy = rng.uniform(0.2, 0.5), rng.uniform(0.2, 0.7)
            hz = rng.uniform(0.2, 0.42)  # low furniture: up to 0.84 m tall (tables, benches)
            clear = all((x - a.x) ** 2 + (y - a.y) ** 2 > (max(hx, hy) + 0.35) ** 2 for a in actors)
            if clear:
                boxes.append(Box((x, y, hz), (hx, hy, hz), rng.uniform(-math.pi, math.pi), _colour(rng, 40, 200)))
                break
    return Props(tuple(boxes), tuple(wall_list), _colour(rng, 90, 180))


def with_pose(actor: SceneActor, **changes) -> SceneActor:
    """A copy of ``actor`` with fields changed (convenience for tests and crop sampling)."""
    return replace(actor, **changes)


__all__ = ["Box", "Props", "SceneActor", "Wall", "sample_appearance", "sample_layout", "sample_props", "with_pose"]
