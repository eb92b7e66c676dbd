"""Per-track smoothing of a facing angle on the unit circle.

An angle cannot be averaged as a number (the mean of 179 deg and -179 deg is 180 deg, not 0), so each
track keeps its facing as a unit vector; a new measurement pulls it by an exponential factor and the
result is normalised back onto the circle. The factor comes from a time constant, ``1 - exp(-dt /
tau)``, so the same smoothing holds at any frame rate, and is scaled by the measurement's
confidence. Optionally the measurement is first blended with the track's direction of motion.
"""

from __future__ import annotations

import numpy as np


def unit_vectors(theta: np.ndarray) -> np.ndarray:
    """(n, 2) unit vectors of angles theta (n,) in radians CCW from +x."""
    return np.stack([np.cos(theta), np.sin(theta)], axis=-1)


def angles(u: np.ndarray) -> np.ndarray:
    """Angles (n,) in [-pi, pi] of vectors u (n, 2)."""
    return np.arctan2(u[:, 1], u[:, 0])


def measurement_weight(dt_s: np.ndarray, time_constant_s: float) -> np.ndarray:
    """Weights (n,) of new measurements dt_s (n,) seconds after each track's last one (1 when smoothing is off)."""
    dt_s = np.maximum(np.asarray(dt_s, dtype=np.float64), 0.0)
    if time_constant_s <= 0.0:
        return np.ones_like(dt_s)
    return -np.expm1(-dt_s / time_constant_s)


def fuse_heading(
    measured: np.ndarray, velocity: np.ndarray, min_speed_mps: float, weight: float, max_speed_mps: float = np.inf
) -> np.ndarray:
    """Measured facing vectors (n, 2) blended with the direction of motion where min_speed_mps < speed <= max_speed_mps.

    A speed no walker reaches (above ``max_speed_mps``) is a track that jumped to another person, not
    a heading: it is not fused.

    A blend of two opposite vectors (someone walking backwards) can vanish; there the measurement is
    kept as it was, so the fusion never invents a facing.
    """
    speed = np.linalg.norm(velocity, axis=1)
    moving = (speed > min_speed_mps) & (speed <= max_speed_mps)
    if not moving.any():
        return measured
    out = measured.copy()
    heading = velocity[moving] / speed[moving, None]
    blend = (1.0 - weight) * measured[moving] + weight * heading
    norm = np.linalg.norm(blend, axis=1)
    ok = norm > 1e-6
    rows = np.flatnonzero(moving)[ok]
    out[rows] = blend[ok] / norm[ok, None]
    return out


def smooth(current: np.ndarray, has_current: np.ndarray, measured: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """Smoothed facing vectors: ``current`` (n, 2) pulled toward unit ``measured`` (n, 2) by ``weight`` (n,).

    A track without a facing yet (``has_current`` False) takes the measurement as it is. A pull
    exactly opposite to the current vector by weight 0.5 lands on zero; the measurement wins then.
    """
    w = np.where(has_current, weight, 1.0)[:, None]
    mixed = (1.0 - w) * current + w * measured
    norm = np.linalg.norm(mixed, axis=1)
    degenerate = norm < 1e-9
    mixed[degenerate] = measured[degenerate]
    norm[degenerate] = 1.0
    return mixed / norm[:, None]
