"""What the temporal mode filters for a method, and how it cuts groups from the filtered scores.

- GROWL (any estimator with ``link_probabilities``, ``threshold_used`` and ``growl_config``): the
  symmetric link matrix its own grouping step thresholds (filtered by ``switching_filter``), cut by that same step
  (``growl.grouping.group_labels`` with the model's threshold and rule). With no history this gives
  exactly the single-frame groups.
- Every other method (GCFF, proximity, REFORM, ...): co-membership, 1 for a pair the method puts in
  one group this frame, else 0 (filtered by ``pair_filter``); the filtered value is then the recent share of frames that grouped
  the pair, cut by average linkage at 1/2 (a pair stays together while most recent frames agree).
  With no history this again gives the single-frame groups.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from common.scene import Frame, Group, groups_from_labels
from services.grouper.estimator import GroupEstimator
from services.grouper.growl.grouping import average_linkage, group_labels

CO_MEMBERSHIP_CUT = 0.5  # a pair is grouped while its filtered co-membership is above one half


def is_growl_like(estimator: GroupEstimator) -> bool:
    """True for estimators whose own grouping step works on a pair probability matrix (GROWL)."""
    return all(hasattr(estimator, a) for a in ("link_probabilities", "threshold_used", "growl_config"))


def co_membership(ids: Sequence[str], groups: Sequence[Sequence[str]]) -> np.ndarray:
    """(n, n) 1.0 where two people share a group, else 0.0 (diagonal 0)."""
    index = {pid: k for k, pid in enumerate(ids)}
    out = np.zeros((len(ids), len(ids)))
    for g in groups:
        rows = [index[m] for m in g]
        out[np.ix_(rows, rows)] = 1.0
    np.fill_diagonal(out, 0.0)
    return out


@dataclass
class FrameScorer:
    """``scores(frame)``: the per-frame pair matrix to filter; ``cut(ids, matrix)``: groups from a (filtered) matrix."""

    estimator: GroupEstimator

    def __post_init__(self) -> None:
        self.probabilistic = is_growl_like(self.estimator)

    @property
    def threshold(self) -> float:
        """The link threshold of a probabilistic method's own cut (0.5 for co-membership)."""
        if not self.probabilistic:
            return CO_MEMBERSHIP_CUT
        est: Any = self.estimator
        return float(est.threshold_used)

    def scores(self, frame: Frame) -> np.ndarray:
        n = len(frame)
        if n < 2:
            return np.zeros((n, n))
        if self.probabilistic:
            est: Any = self.estimator
            return np.asarray(est.link_probabilities(frame), dtype=np.float64)
        return co_membership(frame.ids, self.estimator.predict(frame))

    def cut(self, ids: Sequence[str], matrix: np.ndarray) -> tuple[Group, ...]:
        if len(ids) < 2:
            return ()
        if self.probabilistic:
            est: Any = self.estimator
            labels = group_labels(matrix, self.threshold, est.growl_config.grouping)
        else:
            labels = average_linkage(matrix, CO_MEMBERSHIP_CUT)
        return groups_from_labels(list(ids), labels)
