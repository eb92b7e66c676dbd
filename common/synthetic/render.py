"""Render a synthetic RGB-D frame with labels from a layout of actors and props.

``render`` ray-casts the people (``body.person_ellipsoids``), furniture boxes, walls and the floor
(``raycast.RayCaster``), shades RGB with a headlight Lambert term, and passes depth through the
Kinect-like sensor model (``sensor.apply_depth_sensor``). Labels come from the ideal (noise-free)
render: an actor counts as visible when at least ``min_visible_px`` of its pixels (full-resolution
equivalent) are unoccluded; ``boxes`` holds the box of those pixels. ``groups`` lists the
F-formations restricted to visible members, keeping only those with two or more.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from common.camera import DEFAULT_CAMERA, CameraModel, ray_relative_from_world
from common.scene import Frame, Person, normalise_groups
from common.synthetic.body import person_ellipsoids
from common.synthetic.layout import Props, SceneActor
from common.synthetic.raycast import RayCaster
from common.synthetic.sensor import apply_depth_sensor

BoxXYXY = tuple[float, float, float, float]


@dataclass
class SyntheticFrame:
    """A rendered frame and its labels.

    Attributes:
        rgb: (H, W, 3) uint8. depth_mm: (H, W) uint16, camera z in mm, 0 = no reading.
        camera: the camera that took it. actors: every actor in the layout (visible or not).
        boxes: id -> (x0, y0, x1, y1) pixel box (x1, y1 exclusive) of the visible pixels, for
            visible actors only. visible_px: id -> visible pixel count (every actor, full-res units).
        groups: true F-formations among the visible actors (>= 2 members each).
        props: the furniture and walls.
    """

    rgb: np.ndarray
    depth_mm: np.ndarray
    camera: CameraModel
    actors: tuple[SceneActor, ...]
    boxes: dict[str, BoxXYXY]
    groups: list[list[str]]
    visible_px: dict[str, int] = field(default_factory=dict)
    props: Props = field(default_factory=Props)

    @property
    def visible_actors(self) -> list[SceneActor]:
        return [a for a in self.actors if a.id in self.boxes]

    def labels(self) -> dict[str, dict]:
        """Per visible actor: box, floor position and body centre (robot frame, metres), body
        orientation (robot frame and ray-relative, radians), group index, visible pixels."""
        out = {}
        for a in self.visible_actors:
            out[a.id] = {
                "box": self.boxes[a.id],
                "position": (a.x, a.y, 0.0),
                "centre": (a.x, a.y, 0.55 * a.height_m),
                "theta": a.theta,
                "theta_ray_relative": float(ray_relative_from_world(a.theta, math.atan2(a.y, a.x))),
                "group": a.group,
                "visible_px": self.visible_px[a.id],
            }
        return out

    def scene_frame(self, name: str = "synthetic", visible_only: bool = True) -> Frame:
        """The ground truth as a ``common.scene.Frame`` (robot-frame positions and body
        orientations; groups among the people included)."""
        actors = self.visible_actors if visible_only else list(self.actors)
        people = tuple(Person(a.id, a.x, a.y, a.theta, theta_body=a.theta) for a in actors)
        if visible_only:
            groups = self.groups
        else:
            by_group: dict[int, list[str]] = {}
            for a in self.actors:
                if a.group is not None:
                    by_group.setdefault(a.group, []).append(a.id)
            groups = list(by_group.values())
        return Frame(name, people, normalise_groups(groups))


def _grid(camera: CameraModel, scale: float) -> tuple[np.ndarray, np.ndarray]:
    if scale == 1.0:
        return np.arange(camera.width, dtype=np.float64), np.arange(camera.height, dtype=np.float64)
    step = 1.0 / scale
    if abs(step - round(step)) > 1e-9:
        raise ValueError(f"render scale must be 1/integer (1, 0.5, 0.25 ...), got {scale}")
    step_i = int(round(step))
    us = np.arange(0, camera.width, step_i, dtype=np.float64) + (step_i - 1) / 2.0
    vs = np.arange(0, camera.height, step_i, dtype=np.float64) + (step_i - 1) / 2.0
    return us, vs


def _rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def cast_scene(
    actors: Sequence[SceneActor], props: Props, camera: CameraModel, us: np.ndarray, vs: np.ndarray
) -> tuple[RayCaster, np.ndarray, np.ndarray]:
    """Ray-cast everything on the grid; returns the caster, the owning actor per primitive
    (-1 = not a person) and an RGB colour per primitive (float32, 0-255)."""
    caster = RayCaster(camera, us, vs)
    owners: list[np.ndarray] = []
    colours: list[np.ndarray] = []
    caster.add_plane(np.zeros(3), np.array([0.0, 0.0, 1.0]))
    owners.append(np.array([-1]))
    colours.append(np.array([props.floor_colour], np.float32))
    for wall in props.walls:
        caster.add_plane(np.array([wall.point[0], wall.point[1], 0.0]), np.array([wall.normal[0], wall.normal[1], 0.0]))
        owners.append(np.array([-1]))
        colours.append(np.array([wall.colour], np.float32))
    if props.boxes:
        centres = np.array([b.centre for b in props.boxes], np.float64)
        axes = np.array([_rot_z(b.yaw) for b in props.boxes])
        halves = np.array([b.half_size for b in props.boxes], np.float64)
        caster.add_boxes(centres, axes, halves)
        owners.append(np.full(len(props.boxes), -1))
        colours.append(np.array([b.colour for b in props.boxes], np.float32))
    for index, actor in enumerate(actors):
        ell = person_ellipsoids(actor)
        caster.add_ellipsoids(ell.centres, ell.axes, ell.radii)
        owners.append(np.full(len(ell.radii), index))
        colours.append(np.array(actor.colours, np.float32)[ell.material])
    return caster, np.concatenate(owners), np.concatenate(colours)


def render(
    actors: Sequence[SceneActor],
    camera: CameraModel = DEFAULT_CAMERA,
    rng: np.random.Generator | None = None,
    props: Props | None = None,
    scale: float = 1.0,
    min_visible_px: int = 800,
    noise: bool = True,
) -> SyntheticFrame:
    """Render ``actors`` and ``props`` seen by ``camera``.

    ``scale`` < 1 ray-casts on a coarser grid (e.g. 0.5 = every second pixel) and upsamples by
    pixel repetition — about 3x faster, for live demo feeds. ``noise=False`` gives ideal depth
    and unshaded-noise RGB (for tests of geometry).
    """
    rng = np.random.default_rng(0) if rng is None else rng
    props = Props() if props is None else props
    us, vs = _grid(camera, scale)
    caster, owners, colours = cast_scene(actors, props, camera, us, vs)
    hits = caster.hits
    step = int(round(1.0 / scale))

    # labels from the ideal render
    owner_img = np.where(hits.primitive >= 0, owners[np.maximum(hits.primitive, 0)], -1)
    boxes: dict[str, BoxXYXY] = {}
    visible_px: dict[str, int] = {}
    counts = np.bincount(owner_img.ravel() + 1, minlength=len(actors) + 1)[1:]
    for index, actor in enumerate(actors):
        visible_px[actor.id] = int(counts[index]) * step * step
        if visible_px[actor.id] < min_visible_px:
            continue
        mine = owner_img == index
        rows = np.flatnonzero(mine.any(axis=1))
        cols = np.flatnonzero(mine.any(axis=0))
        half = step / 2.0
        boxes[actor.id] = (
            float(us[cols[0]] - half + 0.5),
            float(vs[rows[0]] - half + 0.5),
            float(us[cols[-1]] + half + 0.5),
            float(vs[rows[-1]] + half + 0.5),
        )
    by_group: dict[int, list[str]] = {}
    for actor in actors:
        if actor.group is not None and actor.id in boxes:
            by_group.setdefault(actor.group, []).append(actor.id)
    groups = [m for m in by_group.values() if len(m) >= 2]

    # RGB: colour x (ambient + headlight Lambert), a little sensor noise
    shade = np.float32(0.35) + np.float32(0.65) * np.clip(hits.shade, 0.0, 1.0)
    if noise:  # luminance noise, one draw per pixel (cheaper than per channel, looks the same)
        shade += rng.standard_normal(shade.shape, dtype=np.float32) * np.float32(0.015)
    palette = np.concatenate([colours, np.array([[40.0, 40.0, 40.0]], np.float32)])  # last = nothing hit
    rgb = palette[hits.primitive] * shade[..., None]
    rgb8 = np.clip(rgb, 0, 255).astype(np.uint8)

    if noise:
        depth_mm = apply_depth_sensor(hits.depth, rng)
    else:
        z = np.where(np.isfinite(hits.depth), np.rint(hits.depth * 1000.0), 0.0)
        depth_mm = np.clip(z, 0, 65535).astype(np.uint16)
    if step > 1:
        rgb8 = np.repeat(np.repeat(rgb8, step, axis=0), step, axis=1)[: camera.height, : camera.width]
        depth_mm = np.repeat(np.repeat(depth_mm, step, axis=0), step, axis=1)[: camera.height, : camera.width]
    return SyntheticFrame(rgb8, depth_mm, camera, tuple(actors), boxes, groups, visible_px, props)
