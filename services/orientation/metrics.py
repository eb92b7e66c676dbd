"""Angular error figures used for the orientation network."""

from __future__ import annotations

import numpy as np

from common.angles import angle_difference


def angular_errors_deg(pred: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Absolute wrapped differences in degrees, in [0, 180]."""
    return np.degrees(np.abs(angle_difference(pred, truth)))


def orientation_scores(pred: np.ndarray, truth: np.ndarray) -> dict:
    """{"mae_deg", "median_deg", "flips" (errors over 90 deg), "n"}."""
    err = angular_errors_deg(pred, truth)
    if len(err) == 0:
        return {"mae_deg": None, "median_deg": None, "flips": 0, "n": 0}
    return {
        "mae_deg": round(float(err.mean()), 2),
        "median_deg": round(float(np.median(err)), 2),
        "flips": int((err > 90).sum()),
        "n": int(len(err)),
    }
