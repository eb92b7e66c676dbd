"""The interface every grouping method implements, so methods are easy to swap and compare.

scikit-learn style: ``fit`` learns from annotated frames and returns the estimator; ``predict``
returns the groups of one frame (tuples of person ids, groups of >= 2 only). Methods that score
pairs also expose ``pair_probabilities`` so services can publish them.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, Sequence

import numpy as np

from common.scene import Frame, Group


class GroupEstimator(ABC):
    """Base class of grouping methods.

    Subclasses declare their tunable parameters in ``params`` (name -> default) and read them as
    attributes; ``set_params`` checks names and coerces types so a CLI ``--set key=value`` works.
    """

    name: str = "estimator"
    params: dict[str, Any] = {}

    def __init__(self, **kwargs: Any) -> None:
        for key, default in self.params.items():
            setattr(self, key, default)
        self.set_params(**kwargs)

    def set_params(self, **kwargs: Any) -> "GroupEstimator":
        for key, value in kwargs.items():
            if key not in self.params:
                known = ", ".join(sorted(self.params)) or "none"
                raise ValueError(f"method '{self.name}' has no parameter '{key}' (known: {known})")
            default = self.params[key]
            setattr(self, key, _coerce(value, default, key))
        return self

    def get_params(self) -> dict[str, Any]:
        return {key: getattr(self, key) for key in self.params}

    def fit(self, frames: Sequence[Frame], validation: Sequence[Frame] | None = None) -> "GroupEstimator":
        """Learn from annotated frames; methods without training return ``self`` unchanged.

        ``validation`` frames, when given, are the only frames used to choose hyperparameters,
        thresholds or checkpoints. Without them a method that needs to choose holds out the last
        contiguous 20 % of ``frames`` (``protocols.temporal_holdout``), never random frames.
        """
        return self

    @abstractmethod
    def predict(self, frame: Frame) -> tuple[Group, ...]:
        """Groups (>= 2 members) of ``frame``; its own ``groups`` field is never read."""

    def pair_probabilities(self, frame: Frame) -> np.ndarray | None:
        """Same-group probability per pair, shape (n, n), symmetric, or ``None`` if not available."""
        return None

    def predict_with_probabilities(self, frame: Frame) -> tuple[tuple[Group, ...], np.ndarray | None]:
        """The groups and the pair probabilities of ``frame`` from one computation.

        A service publishes both per frame; methods whose groups come from the same scores
        (GROWL) override this so the scoring runs once. The default calls both methods.
        """
        return self.predict(frame), self.pair_probabilities(frame)

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({args})"


def _coerce(value: Any, default: Any, key: str) -> Any:
    """Convert CLI strings to the type of the parameter's default."""
    if not isinstance(value, str) or isinstance(default, str) or default is None:
        return value
    try:
        if isinstance(default, bool):
            if value.lower() in ("1", "true", "yes", "on"):
                return True
            if value.lower() in ("0", "false", "no", "off"):
                return False
            raise ValueError
        if isinstance(default, int):
            return int(value)
        if isinstance(default, float):
            return float(value)
    except ValueError:
        raise ValueError(
            f"parameter '{key}' expects {type(default).__name__}, got {value!r}"
        ) from None
    return value
