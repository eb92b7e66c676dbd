"""What all baselines share: a model id made of the method name and its parameters, no weights file."""

from __future__ import annotations

from services.grouper.estimator import GroupEstimator


class Baseline(GroupEstimator):
    """A ``GroupEstimator`` with no trained weights file (CONTRACTS.md: ``sha256 = ""``)."""

    sha256: str = ""
    # parameters that say how to fit, not what the fitted model is; left out of model_id
    fit_only_params: tuple[str, ...] = ("tune",)

    @property
    def model_id(self) -> str:
        """Method name and current (possibly fitted) parameters, e.g. ``gcff(mdl_cm2=30000.0, stride_cm=70.0)``."""
        params = {k: v for k, v in self.get_params().items() if k not in self.fit_only_params and v != ""}
        args = ", ".join(f"{k}={v!r}" for k, v in sorted(params.items()))
        return f"{self.name}({args})"
