"""Orientation training data: synthetic depth crops rendered as a detector would cut them, and
the real NICR-format crop folders.

A synthetic crop: a random Kinect-like camera (height 0.8-1.6 m, pitch -0.05..0.25 rad), one
person at 1.5-7 m anywhere in the field of view with a random body orientation, random build,
pose and accessories; clutter (25 % another person beside or behind, 30 % furniture in front of
the legs, 20 % an object at the side, usually a wall 0.5-4 m behind). The person's box (its
unoccluded pixels) is jittered in centre (sd 4 % of the width, 3 % of the height) and scale
(x0.95-1.15 wide, x0.97-1.1 tall) like a detector's, then the scene is ray-cast on exactly the
crop grid (``preprocess.sample_grid``, in the model's crop mode) and passed through the depth sensor model. The label is the
ray-relative orientation (NICR convention, ``common.camera``).

Two styles. ``plain``: the mannequins and the Kinect-like sensor of the demo scenes
(``common.synthetic``), as above. ``randomised`` (domain randomisation for real sensors): 30 % of
the crops are plain, the others draw clothing (jackets and coats, thicker limbs), looser detector
boxes, and sensor behaviour from wide ranges: axial noise x0.05-1.5 (time-of-flight sensors are
far less noisy at range), fewer or more edge holes and salt dropouts, dropouts at grazing incidence
(far floors, silhouette rims), mixed pixels on discontinuities, and sometimes a 3x3 median filter
(sensor-side smoothing). The ranges are generic and include the plain settings.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import cv2
import numpy as np

from common.camera import CameraModel, ray_relative_from_world
from common.synthetic.body import person_ellipsoids
from common.synthetic.layout import Box, Colour, Props, SceneActor, Wall, sample_appearance
from common.synthetic.raycast import RayCaster
from common.synthetic.render import cast_scene
from common.synthetic.sensor import apply_depth_sensor
from services.orientation.preprocess import CROP_SIZE, crop_depth, sample_grid


def _person_box(actor: SceneActor, camera: CameraModel) -> tuple[float, float, float, float] | None:
    """Box of the actor's pixels when alone (ray-cast every 2nd pixel around its projection)."""
    ell = person_ellipsoids(actor)
    ext = ell.centres[:, None, :] + np.einsum("kij,kj->ki", ell.axes, ell.radii)[:, None, :] * np.array([[-1.0], [1.0]])
    uv = camera.project(ext.reshape(-1, 3))
    if not np.isfinite(uv).all():
        return None
    u0, v0 = np.clip(uv.min(axis=0) - 20, 0, [camera.width - 1, camera.height - 1])
    u1, v1 = np.clip(uv.max(axis=0) + 20, 0, [camera.width - 1, camera.height - 1])
    us = np.arange(int(u0), int(u1) + 1, 2, dtype=np.float64)
    vs = np.arange(int(v0), int(v1) + 1, 2, dtype=np.float64)
    if len(us) < 2 or len(vs) < 2:
        return None
    caster = RayCaster(camera, us, vs)
    caster.add_ellipsoids(ell.centres, ell.axes, ell.radii)
    hit = caster.hits.primitive >= 0
    if hit.sum() < 30:
        return None
    rows, cols = np.flatnonzero(hit.any(axis=1)), np.flatnonzero(hit.any(axis=0))
    return (us[cols[0]] - 0.5, vs[rows[0]] - 0.5, us[cols[-1]] + 1.5, vs[rows[-1]] + 1.5)


def _xyz(values: Sequence[float], what: str) -> tuple[float, float, float]:
    if len(values) != 3:
        raise ValueError(f"box {what}: need 3 values (x, y, z), got {len(values)}: {values}")
    return float(values[0]), float(values[1]), float(values[2])


def _rot_box(rng: np.random.Generator, centre: Sequence[float], half: Sequence[float], colour: Colour | None = None) -> Box:
    if colour is None:
        r, g, b = (int(v) for v in rng.integers(30, 220, 3))
        colour = (r, g, b)
    return Box(_xyz(centre, "centre"), _xyz(half, "half size"), float(rng.uniform(-math.pi, math.pi)), colour)


STYLES = ("plain", "randomised")


def _randomise_clothing(rng: np.random.Generator, appearance: dict) -> dict:
    """``sample_appearance`` output with a jacket or coat (half of the people) and bulkier limbs."""
    appearance = dict(appearance)
    if rng.random() < 0.5:
        appearance["coat"] = float(rng.uniform(0.2, 1.0))
    if rng.random() < 0.6:
        appearance["bulk"] = float(rng.uniform(1.0, 1.5))
    return appearance


def _sensor_options(rng: np.random.Generator) -> dict:
    """Randomised ``apply_depth_sensor`` options (see the module docstring)."""
    return {
        "noise_scale": float(np.exp(rng.uniform(np.log(0.05), np.log(1.5)))),
        "edge_drop": float(rng.uniform(0.0, 0.7)),
        "salt": float(rng.uniform(0.0, 0.015)),
        "blobs": (0, int(rng.integers(0, 4))),
        "blob_max_frac": 0.05,
        "grazing_drop": float(rng.uniform(0.0, 1.0)) if rng.random() < 0.7 else 0.0,
        "mixed_edges": float(rng.uniform(0.0, 0.6)) if rng.random() < 0.5 else 0.0,
    }


def sample_training_crop(
    rng: np.random.Generator, size: tuple[int, int] = CROP_SIZE, mode: str = "stretch", style: str = "plain"
) -> tuple[np.ndarray, float]:
    """One synthetic depth crop (H, W) uint16 mm and its ray-relative orientation (radians)."""
    if style not in STYLES:
        raise ValueError(f"crop style must be one of {STYLES}, got {style!r}")
    randomised = style == "randomised" and rng.random() >= 0.3
    while True:
        camera = CameraModel(525.0, 525.0, 319.5, 239.5, 640, 480, float(rng.uniform(0.8, 1.6)), float(rng.uniform(-0.05, 0.25)))
        half_fov = math.atan(320 / 525) - 0.12
        dist = rng.uniform(1.5, 7.0)
        bear = rng.uniform(-half_fov, half_fov)
        x, y = dist * math.cos(bear), dist * math.sin(bear)
        ray = np.array([math.cos(bear), math.sin(bear)])
        side = np.array([-ray[1], ray[0]])
        theta = rng.uniform(-math.pi, math.pi)
        look = sample_appearance(rng, walking=bool(rng.random() < 0.5))
        target = SceneActor("t", x, y, theta, **(_randomise_clothing(rng, look) if randomised else look))
        actors = [target]
        boxes: list[Box] = []
        walls: list[Wall] = []
        if rng.random() < 0.25:  # another person beside or behind
            if rng.random() < 0.5:
                off = side * rng.choice([-1, 1]) * rng.uniform(0.5, 0.9) + ray * rng.uniform(-0.3, 0.3)
            else:
                off = ray * rng.uniform(0.6, 2.0) + side * rng.uniform(-0.5, 0.5)
            other_theta = rng.uniform(-math.pi, math.pi)
            look = sample_appearance(rng, walking=bool(rng.random() < 0.3))
            actors.append(
                SceneActor("o", x + off[0], y + off[1], other_theta, **(_randomise_clothing(rng, look) if randomised else look))
            )
        if rng.random() < 0.3:  # furniture in front of the legs
            c = np.array([x, y]) - ray * rng.uniform(0.4, 1.0) + side * rng.uniform(-0.3, 0.3)
            hz = rng.uniform(0.2, 0.45)
            boxes.append(_rot_box(rng, (c[0], c[1], hz), (rng.uniform(0.15, 0.4), rng.uniform(0.2, 0.6), hz)))
        if rng.random() < 0.2:  # an object at the side
            c = np.array([x, y]) + side * rng.choice([-1, 1]) * rng.uniform(0.45, 0.8) + ray * rng.uniform(-0.3, 0.5)
            hz = rng.uniform(0.3, 0.95)
            boxes.append(_rot_box(rng, (c[0], c[1], hz), (rng.uniform(0.1, 0.3), rng.uniform(0.1, 0.3), hz)))
        if rng.random() < 0.85:  # a wall behind
            d = dist + rng.uniform(0.5, 4.0)
            yaw = bear + rng.uniform(-0.5, 0.5)
            walls.append(Wall((d * math.cos(yaw), d * math.sin(yaw)), (-math.cos(yaw), -math.sin(yaw)), (128, 128, 128)))
        box = _person_box(target, camera)
        if box is None:
            continue
        bw, bh = box[2] - box[0], box[3] - box[1]
        # randomised: detector boxes 1.5x as loose (centre sd 6 % / 4.5 %, scale x0.925-1.225 / x0.955-1.15)
        jitter = (0.06, 0.045, 0.925, 1.225, 0.955, 1.15) if randomised else (0.04, 0.03, 0.95, 1.15, 0.97, 1.1)
        cx = 0.5 * (box[0] + box[2]) + rng.normal(0, jitter[0]) * bw
        cy = 0.5 * (box[1] + box[3]) + rng.normal(0, jitter[1]) * bh
        bw *= rng.uniform(jitter[2], jitter[3])
        bh *= rng.uniform(jitter[4], jitter[5])
        x0, x1 = max(0.0, cx - bw / 2), min(640.0, cx + bw / 2)
        y0, y1 = max(0.0, cy - bh / 2), min(480.0, cy + bh / 2)
        if x1 - x0 < 8 or y1 - y0 < 24:
            continue
        us, vs = sample_grid((x0, y0, x1, y1), size, mode)
        caster, _, _ = cast_scene(actors, Props(tuple(boxes), tuple(walls)), camera, us.astype(np.float64), vs.astype(np.float64))
        if randomised:
            depth = apply_depth_sensor(caster.hits.depth, rng, shade=caster.hits.shade, **_sensor_options(rng))
            if rng.random() < 0.3:
                depth = cv2.medianBlur(depth, 3)
        else:
            depth = apply_depth_sensor(caster.hits.depth, rng, blobs=(0, 3), blob_max_frac=0.05)
        outside = ((vs < 0) | (vs >= 480))[:, None] | ((us < 0) | (us >= 640))[None, :]
        depth[outside] = 0  # beyond the image: no reading, as at run time
        phi = float(ray_relative_from_world(theta, bear))
        return depth, phi


def _chunk(args: tuple) -> tuple[np.ndarray, np.ndarray]:
    seed, start, count, mode, style = args
    rng = np.random.default_rng([seed, start])
    crops = np.zeros((count,) + CROP_SIZE, np.uint16)
    labels = np.zeros(count, np.float32)
    for i in range(count):
        crops[i], labels[i] = sample_training_crop(rng, mode=mode, style=style)
    return crops, labels


def make_synthetic_crops(
    n: int, seed: int, workers: int = 1, chunk: int = 500, progress=None, mode: str = "stretch", style: str = "plain"
) -> tuple[np.ndarray, np.ndarray]:
    """``n`` crops (n, H, W) uint16 and labels (n,) float32 radians; deterministic for (n, seed,
    chunk, mode, style) whatever the number of worker processes."""
    if style not in STYLES:
        raise ValueError(f"crop style must be one of {STYLES}, got {style!r}")
    jobs = [(seed, s, min(chunk, n - s), mode, style) for s in range(0, n, chunk)]
    parts: list[tuple[np.ndarray, np.ndarray]] = []
    if workers <= 1:
        for job in jobs:
            parts.append(_chunk(job))
            if progress:
                progress(len(parts), len(jobs))
    else:
        with ProcessPoolExecutor(workers) as pool:
            for part in pool.map(_chunk, jobs):
                parts.append(part)
                if progress:
                    progress(len(parts), len(jobs))
    if not parts:
        return np.zeros((0,) + CROP_SIZE, np.uint16), np.zeros(0, np.float32)
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def load_crop_folder(
    folder: str | Path, size: tuple[int, int] = CROP_SIZE, use_mask: bool = False, mode: str = "stretch"
) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """A folder laid out like the NICR examples (``json/<name>.json`` with ``Degree``,
    ``small_patches/<name>_Depth.pgm`` uint16 mm, optional ``<name>_Mask.png``) -> crops
    (n, H, W) uint16 resampled on the crop grid, labels (n,) radians, names.

    The whole patch is the box. ``use_mask`` zeroes depth outside the data set's person mask
    (by default the net's own depth-band mask is used, as at run time)."""
    folder = Path(folder)
    json_dir, patch_dir = folder / "json", folder / "small_patches"
    if not json_dir.is_dir() or not patch_dir.is_dir():
        raise FileNotFoundError(f"{folder}: expected 'json/' and 'small_patches/' sub-folders (NICR layout)")
    names = sorted(p.stem for p in json_dir.glob("*.json"))
    if not names:
        raise ValueError(f"{json_dir}: no .json label files")
    crops, labels = [], []
    for name in names:
        try:
            degree = float(json.loads((json_dir / f"{name}.json").read_text())["Degree"])
        except (KeyError, ValueError, TypeError, json.JSONDecodeError) as exc:
            raise ValueError(f"{json_dir / (name + '.json')}: no numeric 'Degree' label ({exc})") from None
        depth_path = patch_dir / f"{name}_Depth.pgm"
        depth = cv2.imread(str(depth_path), cv2.IMREAD_UNCHANGED)
        if depth is None or depth.dtype != np.uint16 or depth.ndim != 2:
            raise ValueError(f"{depth_path}: missing or not a 16-bit single-channel depth image")
        if use_mask:
            mask = cv2.imread(str(patch_dir / f"{name}_Mask.png"), cv2.IMREAD_GRAYSCALE)
            if mask is None or mask.shape != depth.shape:
                raise ValueError(f"{patch_dir / (name + '_Mask.png')}: missing or wrong size")
            depth = np.where(mask > 0, depth, 0).astype(np.uint16)
        crops.append(crop_depth(depth, (0, 0, depth.shape[1], depth.shape[0]), size, mode))
        labels.append(math.radians(degree))
    return np.stack(crops), np.array(labels, np.float32), names
