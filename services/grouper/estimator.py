"""The interface every grouping method implements, so methods are easy to swap and compare.

"Estimator" here means one thing: a fit/predict grouping object, a ``GroupEstimator``. They follow
scikit-learn's rules, so ``sklearn.base.clone`` gives an unfitted copy with the same parameters:

* every parameter is an explicit keyword of the subclass's ``__init__``, stored unchanged under its
  own name; ``get_params`` / ``set_params`` come from ``sklearn.base.BaseEstimator``;
* ``fit`` learns from annotated frames, returns the estimator, never writes a parameter, and
  starts from scratch each time (nothing of an earlier fit survives); what it learns lives in
  attributes whose names end in ``_`` (``stride_cm_``, ``classifier_``, ``threshold_``);
* ``predict`` returns the groups of one frame (tuples of person ids, groups of >= 2 only). A method
  whose parameters alone define a model (GCFF, proximity, GROWL's bundled model) predicts unfitted
  with them; one that must learn first (REFORM) raises ``sklearn.exceptions.NotFittedError``;
* methods that score pairs also expose ``pair_probabilities``, and ``predict_with_probabilities``
  returns both from one computation (a service publishes both per frame).

Command-line values arrive as strings (``--set key=value``): ``coerce_params`` converts them to
the type of each parameter's default before the estimator is built.
"""

from __future__ import annotations

import inspect
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator

from common.scene import Frame, Group


class GroupEstimator(BaseEstimator, ABC):
    """Base class of grouping methods (subclasses declare their parameters in ``__init__``)."""

    name: str = "estimator"

    # -- parameters ----------------------------------------------------------------------------
    @classmethod
    def param_defaults(cls) -> dict[str, Any]:
        """Parameter name -> default, read from the subclass's ``__init__`` signature."""
        return {name: cls._default_of(name) for name in cls._get_param_names()}

    @classmethod
    def _default_of(cls, name: str) -> Any:
        return inspect.signature(cls.__init__).parameters[name].default

    @classmethod
    def coerce_params(cls, params: dict[str, Any]) -> dict[str, Any]:
        """``params`` with unknown names rejected and strings converted to each default's type."""
        defaults = cls.param_defaults()
        out = {}
        for key, value in params.items():
            if key not in defaults:
                known = ", ".join(sorted(defaults)) or "none"
                raise ValueError(f"method '{cls.name}' has no parameter '{key}' (known: {known})")
            out[key] = _coerce(value, defaults[key], key)
        return out

    def set_params(self, **params: Any) -> GroupEstimator:
        """scikit-learn's ``set_params`` after ``coerce_params`` (names checked, strings converted)."""
        super().set_params(**self.coerce_params(params))
        self.check_params()
        return self

    def check_params(self) -> None:
        """Raise ``ValueError`` naming a parameter whose value the method cannot use.

        Called by ``methods.make_method`` (fail before reading any file) and at the start of
        ``fit``; the base class accepts everything.
        """

    def fitted_attributes(self) -> dict[str, Any]:
        """What ``fit`` learnt that can be written as JSON: the scalar ``_`` attributes."""
        out: dict[str, Any] = {}
        for key, value in vars(self).items():
            if key.endswith("_") and not key.startswith("_"):
                if isinstance(value, np.generic):
                    value = value.item()
                if value is None or isinstance(value, (bool, int, float, str)):
                    out[key] = value
        return out

    # -- learning and prediction ---------------------------------------------------------------
    def fit(self, frames: Sequence[Frame], validation: Sequence[Frame] | None = None) -> GroupEstimator:
        """Learn from annotated frames; methods without training return ``self`` unchanged.

        ``validation`` frames, when given, are the only frames used to choose hyperparameters,
        thresholds or checkpoints. Without them a method that needs to choose holds out the last
        contiguous 20 % of ``frames`` (``protocols.temporal_holdout``), never random frames.
        """
        self.check_params()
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

    def __repr__(self, N_CHAR_MAX: int = 700) -> str:  # signature of BaseEstimator.__repr__
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params(deep=False).items())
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
        raise ValueError(f"parameter '{key}' expects {type(default).__name__}, got {value!r}") from None
    return value
