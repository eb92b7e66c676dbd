"""Proximity baseline: people closer than a distance are linked; groups are connected components.

Orientation is ignored. The one parameter, ``distance_m``, is chosen in ``fit`` by Setti F1 at
T = 2/3 over a grid, on the validation frames when given, else on the training frames (nothing
else is learned, so the training frames are a fair place to tune it).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from common.group_metric import TWO_THIRDS, score_frames
from common.pair_graph import groups_from_adjacency
from common.scene import Frame, Group
from services.grouper.baselines.base import Baseline

DISTANCE_GRID_M = tuple(np.round(np.arange(0.5, 3.01, 0.1), 2))


class Proximity(Baseline):
    """People closer than ``distance_m`` are linked. ``fit`` sets ``distance_m_`` (the grid's choice,
    or ``distance_m`` itself with ``tune=false``); unfitted, ``predict`` uses ``distance_m``."""

    name = "proximity"

    def __init__(self, distance_m: float = 1.5, tune: bool = True) -> None:
        self.distance_m = distance_m
        self.tune = tune

    @staticmethod
    def _adjacency(frame: Frame, distance_m: float) -> np.ndarray:
        pos = frame.positions()
        dist = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=-1)
        adj = dist < distance_m
        np.fill_diagonal(adj, False)
        return adj

    def fit(self, frames: Sequence[Frame], validation: Sequence[Frame] | None = None) -> Proximity:
        self.check_params()
        tune_on = list(validation) if validation else list(frames)
        self.distance_m_ = float(self.distance_m)
        if not self.tune or not tune_on:
            return self
        truths = [f.groups for f in tune_on]
        best: tuple[float, float] | None = None
        for d in DISTANCE_GRID_M:
            preds = [groups_from_adjacency(f.ids, self._adjacency(f, d)) for f in tune_on]
            f1 = score_frames(truths, preds, TWO_THIRDS).f1
            if best is None or f1 > best[0]:
                best = (f1, float(d))
        assert best is not None  # the grid is not empty
        self.distance_m_ = best[1]
        return self

    def distance(self) -> float:
        """The link distance ``predict`` uses: the fitted one, else ``distance_m``."""
        return float(getattr(self, "distance_m_", self.distance_m))

    def model_settings(self) -> dict[str, Any]:
        return {"distance_m": self.distance()}

    def predict(self, frame: Frame) -> tuple[Group, ...]:
        return groups_from_adjacency(frame.ids, self._adjacency(frame, self.distance()))

    def pair_probabilities(self, frame: Frame) -> np.ndarray:
        """1.0 for pairs closer than the link distance, else 0.0 (a hard decision, not calibrated)."""
        return self._adjacency(frame, self.distance()).astype(np.float64)
