"""Angles in radians: the one wrapping helper every module uses.

Orientation conventions (NICR, ray-relative, robot frame) are described in ``common.camera``; this
module only says how two angles are compared, so that a facing error is computed one way everywhere.
"""

from __future__ import annotations

import math

import numpy as np


def wrap_angle(a: float | np.ndarray) -> np.ndarray:
    """Wrap radians into [-pi, pi) (elementwise; a scalar comes back as a 0-d array)."""
    return (np.asarray(a, dtype=np.float64) + math.pi) % (2 * math.pi) - math.pi


def angle_difference(a: float | np.ndarray, b: float | np.ndarray) -> np.ndarray:
    """Signed difference ``a - b`` wrapped into [-pi, pi); ``abs`` of it is the angular error."""
    return wrap_angle(np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64))
