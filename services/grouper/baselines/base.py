"""What all baselines share: a model id made of the method name and its parameters, no weights file."""

from __future__ import annotations

from services.grouper.estimator import GroupEstimator


class Baseline(GroupEstimator):
    """A ``GroupEstimator`` with no trained weights file (CONTRACTS.md: ``sha256 = ""``)."""

    sha256: str = ""

    @property
    def model_id(self) -> str:
        """Method name and current (possibly fitted) parameters, e.g. ``gcff(stride_cm=70.0, ...)``."""
        args = ", ".join(f"{k}={v!r}" for k, v in sorted(self.get_params().items()))
        return f"{self.name}({args})"
