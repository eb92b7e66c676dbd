"""What all baselines share: a model id that names the model they predict with, no weights file."""

from __future__ import annotations

from typing import Any

from services.grouper.estimator import GroupEstimator


class Baseline(GroupEstimator):
    """A ``GroupEstimator`` with no trained weights file (``sha256 = ""``)."""

    sha256: str = ""

    def model_settings(self) -> dict[str, Any]:
        """The settings ``predict`` uses now: the fitted ``_`` values after ``fit``, else the
        parameters' own. Named without the trailing ``_`` (``stride_cm``), as the parameters are."""
        return {}

    @property
    def model_id(self) -> str:
        """Method name and the settings it predicts with, e.g. ``gcff(mdl_cm2=30000.0, stride_cm=70.0)``."""
        args = ", ".join(f"{k}={v!r}" for k, v in sorted(self.model_settings().items()))
        return f"{self.name}({args})"
