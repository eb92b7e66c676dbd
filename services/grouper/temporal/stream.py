"""``TemporalGrouping``: one grouping method run causally over one stream of frames.

Per frame: the method's pair scores (``frame_scores``), filtered with the stream's past, cut into
groups by the method's own step. Link probabilities (GROWL) go through the switching-state filter
(``switching_filter``), co-membership (every other method) through the exponential one
(``pair_filter``); ``filter_kind`` (``switching`` or ``exponential``) overrides that default.
``memory`` is the filter factor per frame, for data files whose frames are evenly spaced;
``time_constant_s`` (the service, frames at whatever rate tracking delivers) makes it per second
instead: memory = exp(-dt / time_constant_s) for a frame dt seconds after the last. A stream
break (``reset``) forgets everything.
"""

from __future__ import annotations

import math

import numpy as np

from common.scene import Frame, Group
from services.grouper.estimator import GroupEstimator
from services.grouper.temporal.frame_scores import FrameScorer
from services.grouper.temporal.pair_filter import PairFilter, check_memory
from services.grouper.temporal.switching_filter import SwitchingPairFilter

SWITCHING, EXPONENTIAL = "switching", "exponential"


def default_filter_kind(scorer: FrameScorer) -> str:
    """Link probabilities: the switching filter; co-membership: the exponential one."""
    return SWITCHING if scorer.probabilistic else EXPONENTIAL


def check_filter_kind(kind: str | None, scorer: FrameScorer) -> str:
    """``kind`` (None: the default for ``scorer``); ``ValueError`` for an unknown one, or the
    switching filter for a method without probabilities."""
    if kind is None:
        return default_filter_kind(scorer)
    if kind not in (SWITCHING, EXPONENTIAL):
        raise ValueError(f"temporal filter: unknown kind {kind!r} (known: {SWITCHING}, {EXPONENTIAL})")
    if kind == SWITCHING and not scorer.probabilistic:
        raise ValueError("temporal filter 'switching' needs link probabilities; this method gives co-membership only")
    return kind


class TemporalGrouping:
    """``step(frame[, dt_s]) -> (groups, filtered pair scores)``; see the module docstring."""

    def __init__(
        self,
        estimator: GroupEstimator,
        memory: float = 0.0,
        time_constant_s: float | None = None,
        filter_kind: str | None = None,
    ) -> None:
        self.scorer = FrameScorer(estimator)
        self.filter_kind = check_filter_kind(filter_kind, self.scorer)
        self.memory = check_memory(memory, "temporal memory")
        if time_constant_s is not None and not (math.isfinite(time_constant_s) and time_constant_s > 0):
            raise ValueError(f"temporal time constant: must be a finite number of seconds > 0, got {time_constant_s!r}")
        self.time_constant_s = time_constant_s
        self.filter: PairFilter | SwitchingPairFilter = (
            SwitchingPairFilter(self.scorer.threshold) if self.filter_kind == SWITCHING else PairFilter()
        )

    def reset(self) -> None:
        self.filter.reset()

    def memory_for(self, dt_s: float | None) -> float:
        """The filter factor for a frame ``dt_s`` seconds after the last (per frame without a time constant)."""
        if self.time_constant_s is None or dt_s is None:
            return self.memory
        return math.exp(-max(0.0, dt_s) / self.time_constant_s)

    def step(self, frame: Frame, dt_s: float | None = None) -> tuple[tuple[Group, ...], np.ndarray]:
        return self.step_scores(frame.ids, self.scorer.scores(frame), dt_s)

    def step_scores(self, ids: list[str], scores: np.ndarray, dt_s: float | None = None) -> tuple[tuple[Group, ...], np.ndarray]:
        """As ``step`` from precomputed per-frame scores (selection reuses one network pass per frame)."""
        filtered = self.filter.update(ids, scores, self.memory_for(dt_s))
        return self.scorer.cut(ids, filtered), filtered

    def run(self, stream: list[Frame]) -> list[tuple[Group, ...]]:
        """Groups of each frame of one stream, in order, from a fresh filter."""
        self.reset()
        return [self.step(f)[0] for f in stream]
