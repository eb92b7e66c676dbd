"""``GROWL``: the GROWL link predictor behind the ``GroupEstimator`` interface.

``make_method("growl")`` loads the bundled default model (``models/growl/default.pt``, the ``best``
configuration trained on every shared metric dataset, see its manifest) the first time it is needed;
``make_method("growl", model="path")`` loads another file. ``fit`` trains a fresh network of the named
configuration, replacing any loaded model, so protocols never score the bundled model.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from sklearn.exceptions import NotFittedError

from common.scene import Frame, Group
from services.grouper.estimator import GroupEstimator
from services.grouper.growl import checkpoint
from services.grouper.growl.config import GrowlConfig, get_config
from services.grouper.growl.features import frame_arrays
from services.grouper.growl.inference import directed_probabilities, groups_from_probabilities, link_matrix
from services.grouper.protocols import temporal_holdout


class GROWL(GroupEstimator):
    """GraphSAGE-mean link prediction over the observable people graph, grouped by the configured rule.

    Params:
        model: model file to load ("" = the bundled default, loaded lazily; ignored after ``fit``).
        config: configuration ``fit`` trains (``best`` or ``paper``).
        seed: training seed.
        epochs: training epochs (0 = the configuration's).
        max_steps: cap on optimiser steps (0 = none); see ``training.train``.
        threshold: link threshold override (negative = the model's own, chosen on validation).
        threads: torch intra-op threads while this estimator runs (1 = one core).
        progress: show a training progress bar.

    The model, trained by ``fit`` or loaded from ``model`` on first use, lives in ``network_``,
    ``growl_config_`` and ``threshold_`` (the link threshold chosen on validation frames), with
    ``model_id_`` and ``sha256_`` naming it and ``training_`` (after ``fit``) its training report.
    """

    name = "growl"

    def __init__(
        self,
        model: str = "",
        config: str = "best",
        seed: int = 0,
        epochs: int = 0,
        max_steps: int = 0,
        threshold: float = -1.0,
        threads: int = 1,
        progress: bool = False,
    ) -> None:
        self.model = model
        self.config = config
        self.seed = seed
        self.epochs = epochs
        self.max_steps = max_steps
        self.threshold = threshold
        self.threads = threads
        self.progress = progress

    def check_params(self) -> None:
        get_config(self.config)  # names the unknown configuration

    # -- model state ---------------------------------------------------------------------------
    def _ensure_model(self) -> None:
        if hasattr(self, "network_"):
            return
        path = self.model or str(checkpoint.DEFAULT_MODEL)
        loaded = checkpoint.load(path)
        self.network_, self.growl_config_, self.threshold_ = loaded.net, loaded.config, loaded.threshold
        self.sha256_ = loaded.sha256
        self.model_id_ = str(loaded.meta.get("model_id") or f"growl:{path}")

    @property
    def model_id(self) -> str:
        """The loaded or fitted model's id ("" before either; reading it loads nothing)."""
        return getattr(self, "model_id_", "")

    @property
    def sha256(self) -> str:
        """SHA-256 of the loaded or fitted model's bytes ("" before either)."""
        return getattr(self, "sha256_", "")

    @property
    def threshold_used(self) -> float:
        self._ensure_model()
        return self.threshold_ if self.threshold < 0 else float(self.threshold)

    @property
    def growl_config(self) -> GrowlConfig:
        self._ensure_model()
        return self.growl_config_

    def fit(self, frames: Sequence[Frame], validation: Sequence[Frame] | None = None) -> GROWL:
        """Train a fresh network of ``config`` (whatever was loaded or fitted before is dropped)."""
        from services.grouper.growl.training import train  # training code is not needed to predict

        self.check_params()
        frames = list(frames)
        if validation is None:
            frames, validation = temporal_holdout(frames)
        config = get_config(self.config)
        with _threads(self.threads):
            result = train(
                config,
                frames,
                validation,
                seed=self.seed,
                progress=self.progress,
                epochs=self.epochs or None,
                max_steps=self.max_steps,
            )
        self.network_, self.growl_config_, self.threshold_ = result.net, config, result.threshold
        self.sha256_ = checkpoint.sha256_bytes(checkpoint.to_bytes(result.net, config, result.threshold))
        self.model_id_ = f"growl-{self.config}-seed{self.seed}-fitted"
        self.training_ = {
            "epoch": result.epoch,
            "threshold": result.threshold,
            "validation": result.validation,
            "seconds": result.seconds,
        }
        return self

    # -- inference -----------------------------------------------------------------------------
    def _directed(self, frames: Sequence[Frame]) -> list[np.ndarray]:
        self._ensure_model()
        with _threads(self.threads):
            return directed_probabilities(self.network_, self.growl_config_, [frame_arrays(f) for f in frames])

    def predict(self, frame: Frame) -> tuple[Group, ...]:
        return self.predict_many([frame])[0]

    def predict_many(self, frames: Sequence[Frame]) -> list[tuple[Group, ...]]:
        """Groups of several frames in one batched pass (faster than ``predict`` per frame)."""
        frames = list(frames)
        out: list[tuple[Group, ...]] = [()] * len(frames)
        todo = [k for k, f in enumerate(frames) if len(f) >= 2]
        if not todo:
            return out
        probs = self._directed([frames[k] for k in todo])
        for k, p in zip(todo, probs):
            out[k] = groups_from_probabilities(frames[k].ids, p, self.growl_config, self.threshold_used)
        return out

    def pair_probabilities(self, frame: Frame) -> np.ndarray:
        """Symmetric ``(n, n)`` same-group probabilities (mean of both orders), diagonal 0."""
        n = len(frame)
        if n < 2:
            return np.zeros((n, n))
        return _symmetric(self._directed([frame])[0])

    def predict_with_probabilities(self, frame: Frame) -> tuple[tuple[Group, ...], np.ndarray]:
        """Groups and symmetric pair probabilities from one network pass (a service publishes both)."""
        n = len(frame)
        if n < 2:
            return (), np.zeros((n, n))
        d = self._directed([frame])[0]
        groups = groups_from_probabilities(frame.ids, d, self.growl_config, self.threshold_used)
        return groups, _symmetric(d)

    def link_probabilities(self, frame: Frame) -> np.ndarray:
        """The symmetric matrix the grouping step thresholds (see ``inference.link_matrix``)."""
        if len(frame) < 2:
            return np.zeros((len(frame), len(frame)))
        return link_matrix(self._directed([frame])[0], self.growl_config)


def _symmetric(directed: np.ndarray) -> np.ndarray:
    """Mean of both scoring orders, diagonal 0: the published same-group probability."""
    p = 0.5 * (directed + directed.T)
    np.fill_diagonal(p, 0.0)
    return p


class _threads:
    """Context manager: run torch with ``n`` intra-op threads, then restore."""

    def __init__(self, n: int) -> None:
        self.n = max(1, int(n))

    def __enter__(self) -> None:
        self.before = torch.get_num_threads()
        if self.before != self.n:
            torch.set_num_threads(self.n)

    def __exit__(self, *exc: object) -> None:
        if torch.get_num_threads() != self.before:
            torch.set_num_threads(self.before)


class GROWLPaper(GROWL):
    """GROWL in the ``paper`` configuration (``--method growl-paper``). Nothing is bundled for it: ``fit``
    first, or pass ``model=`` a file trained with ``train --config paper``."""

    name = "growl-paper"

    def __init__(
        self,
        model: str = "",
        config: str = "paper",
        seed: int = 0,
        epochs: int = 0,
        max_steps: int = 0,
        threshold: float = -1.0,
        threads: int = 1,
        progress: bool = False,
    ) -> None:
        super().__init__(model, config, seed, epochs, max_steps, threshold, threads, progress)

    def _ensure_model(self) -> None:
        if not hasattr(self, "network_") and not self.model:
            raise NotFittedError("growl-paper has no bundled model: fit it under a protocol or pass model=FILE")
        super()._ensure_model()
