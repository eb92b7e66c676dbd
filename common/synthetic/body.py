"""Articulated people made of ellipsoids.

A person is built in a local frame (+x = the direction the body faces, +y = the person's left,
z up, feet on z = 0) from a skeleton whose proportions follow the body height, then moved to
its floor position and orientation. Each part is an ellipsoid (centre, three axes, three radii)
tagged with a material (skin, top, bottoms, shoes, hair, accessory) for colouring.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SKIN, TOP, BOTTOM, SHOES, HAIR, ACCESSORY = range(6)


@dataclass(frozen=True)
class Ellipsoids:
    """A set of ellipsoids: centres (k, 3), axes (k, 3, 3) (columns = unit axes), radii (k, 3),
    material (k,) int."""

    centres: np.ndarray
    axes: np.ndarray
    radii: np.ndarray
    material: np.ndarray


def _rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _frame_along(direction: np.ndarray) -> np.ndarray:
    """An orthonormal basis (columns) whose third axis is ``direction``."""
    z = direction / (np.linalg.norm(direction) + 1e-12)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.array([helper[1] * z[2] - helper[2] * z[1], helper[2] * z[0] - helper[0] * z[2], helper[0] * z[1] - helper[1] * z[0]])
    x /= math.sqrt(float(x @ x))
    y = np.array([z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]])
    return np.stack([x, y, z], axis=1)


class _Builder:
    def __init__(self) -> None:
        self.c: list[np.ndarray] = []
        self.a: list[np.ndarray] = []
        self.r: list[tuple[float, float, float]] = []
        self.m: list[int] = []

    def blob(self, centre, radii, material: int, axes: np.ndarray | None = None) -> None:
        self.c.append(np.asarray(centre, dtype=np.float64))
        self.a.append(np.eye(3) if axes is None else axes)
        r = [float(x) for x in radii]
        if len(r) != 3:
            raise ValueError(f"blob radii: need 3 semi-axes (x, y, z), got {len(r)}: {r}")
        self.r.append((r[0], r[1], r[2]))
        self.m.append(material)

    def limb(self, p: np.ndarray, q: np.ndarray, thickness: float, material: int, thickness2: float | None = None) -> None:
        """An ellipsoid spanning the segment p-q (slightly overlapping both joints)."""
        half = 0.5 * float(np.linalg.norm(q - p)) + 0.35 * thickness
        t2 = thickness if thickness2 is None else thickness2
        self.blob(0.5 * (p + q), (thickness, t2, half), material, _frame_along(q - p))

    def build(self) -> Ellipsoids:
        return Ellipsoids(np.array(self.c), np.array(self.a), np.array(self.r), np.array(self.m, dtype=np.int64))


def person_ellipsoids(actor) -> Ellipsoids:
    """The ellipsoids of ``actor`` (a ``SceneActor``) in the robot frame."""
    H = actor.height_m
    w, d = actor.width_scale, actor.depth_scale
    bulk, coat = float(actor.bulk), float(actor.coat)
    b = _Builder()

    hip_z = 0.52 * H
    thigh, shin = 0.245 * H, 0.235 * H
    ankle_z = 0.04 * H
    # Legs: swing in the sagittal (x-z) plane; the back leg bends at the knee when walking.
    for side, swing in ((+1, actor.stride), (-1, -actor.stride)):
        hip = np.array([0.0, side * 0.085 * w, hip_z])
        knee = hip + thigh * np.array([math.sin(swing), 0.0, -math.cos(swing)])
        bend = max(0.0, -swing) * 1.2
        shin_dir = np.array([math.sin(swing - bend), 0.0, -math.cos(swing - bend)])
        ankle = knee + shin * shin_dir
        ankle[2] = max(ankle[2], ankle_z)
        b.limb(hip, knee, 0.075 * w * bulk, BOTTOM, 0.07 * w * bulk)
        b.limb(knee, ankle, 0.052 * w * bulk, BOTTOM)
        b.blob(ankle + np.array([0.06, 0.0, -0.015]), (0.12, 0.05, 0.04), SHOES)

    # Torso, leaning forward about the hips.
    lean = _rot_y(actor.lean)

    def torso(p) -> np.ndarray:
        p = np.asarray(p, dtype=np.float64)
        return lean @ (p - [0.0, 0.0, hip_z]) + [0.0, 0.0, hip_z]

    b.blob(torso([0.0, 0.0, hip_z + 0.01 * H]), (0.10 * d, 0.165 * w, 0.075 * H), BOTTOM, lean)
    b.blob(torso([0.0, 0.0, 0.62 * H]), (0.095 * d, 0.15 * w, 0.075 * H), TOP, lean)
    b.blob(torso([0.005, 0.0, 0.715 * H]), (0.11 * d, 0.175 * w, 0.095 * H), TOP, lean)
    if actor.belly:
        b.blob(torso([0.05 * d, 0.0, 0.60 * H]), (0.11 * d, 0.14 * w, 0.08 * H), TOP, lean)
    if actor.skirt:
        b.blob(torso([0.0, 0.0, 0.44 * H]), (0.17 * d, 0.21 * w, 0.14 * H), BOTTOM)
    if coat > 0:  # a jacket or coat: fuller chest and waist, a hem over the hips (longer coats: the thighs)
        b.blob(torso([0.0, 0.0, 0.66 * H]), ((0.115 + 0.03 * coat) * d, (0.17 + 0.03 * coat) * w, 0.12 * H), TOP, lean)
        b.blob(
            torso([0.0, 0.0, (0.54 - 0.08 * coat) * H]),
            ((0.11 + 0.03 * coat) * d, (0.17 + 0.04 * coat) * w, (0.07 + 0.08 * coat) * H),
            TOP,
            lean,
        )
    if actor.backpack:
        b.blob(torso([-0.15 * d - 0.05, 0.0, 0.71 * H]), (0.08, 0.15, 0.16), ACCESSORY, lean)

    # Arms: swing opposite to the legs, abducted a little, forearms bent forward.
    shoulder_z = 0.815 * H
    upper, fore = 0.17 * H, 0.15 * H
    for side, swing in ((+1, -actor.arm_swing), (-1, actor.arm_swing)):
        shoulder = torso([0.0, side * 0.19 * w, shoulder_z])
        ab = actor.abduction
        upper_dir = np.array([math.sin(swing), side * math.sin(ab), -math.cos(swing) * math.cos(ab)])
        elbow = shoulder + upper * upper_dir / np.linalg.norm(upper_dir)
        bend = actor.elbow_bend
        fore_dir = np.array([math.sin(swing + bend), side * math.sin(ab) * 0.5, -math.cos(swing + bend)])
        wrist = elbow + fore * fore_dir / np.linalg.norm(fore_dir)
        b.blob(shoulder, (0.06 * bulk, 0.06 * bulk, 0.06 * bulk), TOP)
        b.limb(shoulder, elbow, 0.045 * w * bulk, TOP)
        b.limb(elbow, wrist, 0.037 * w * (bulk if actor.long_sleeves else 1.0), TOP if actor.long_sleeves else SKIN)
        hand = wrist + 0.04 * fore_dir / np.linalg.norm(fore_dir)
        b.blob(hand, (0.035, 0.025, 0.05), SKIN)
        if actor.bag and side == -1:
            b.blob(hand + np.array([0.0, 0.0, -0.16]), (0.05, 0.15, 0.12), ACCESSORY)

    # Neck and head; the head may turn and nod relative to the body (labels follow the body).
    neck_top = torso([0.01, 0.0, 0.87 * H])
    b.blob(torso([0.0, 0.0, 0.85 * H]), (0.05, 0.055, 0.045 * H), SKIN)
    head_rot = lean @ _rot_z(actor.head_yaw) @ _rot_y(actor.head_pitch)
    head_c = neck_top + head_rot @ np.array([0.01, 0.0, 0.065 * H])
    hs = H / 1.75
    b.blob(head_c, (0.10 * hs, 0.078 * hs, 0.115 * hs), SKIN, head_rot)
    b.blob(head_c + head_rot @ np.array([0.09 * hs, 0.0, -0.01]), (0.025, 0.015, 0.025), SKIN, head_rot)
    if actor.hair:
        b.blob(head_c + head_rot @ np.array([-0.02, 0.0, 0.03]), (0.105 * hs, 0.085 * hs, 0.1 * hs), HAIR, head_rot)

    local = b.build()
    rot = _rot_z(actor.theta)
    centres = local.centres @ rot.T + np.array([actor.x, actor.y, 0.0])
    axes = np.einsum("ij,kjl->kil", rot, local.axes)
    return Ellipsoids(centres, axes, local.radii, local.material)
