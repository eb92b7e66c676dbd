"""The trivial baseline: everybody in the frame forms one group.

It shows what a lenient scorer rewards: GROWL's published scorer gives it F1 = 1.0, Setti's metric
gives it 0.744 on Cocktail Party and 0 where several groups stand apart (docs/REFERENCES.md §1.7, §2.4).
"""

from __future__ import annotations

from common.scene import Frame, Group
from services.grouper.baselines.base import Baseline


class OneGroup(Baseline):
    """No parameters and nothing to learn: ``fit`` only returns the estimator."""

    name = "one-group"

    def predict(self, frame: Frame) -> tuple[Group, ...]:
        return (tuple(frame.ids),) if len(frame) >= 2 else ()
