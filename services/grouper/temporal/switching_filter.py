"""A switching-state filter over pair link probabilities: each pair is together or apart, and may
switch between frames; the network's probability is this frame's evidence.

Per pair, a two-state hidden Markov chain: between two frames the pair switches state with
probability ``h``, and a frame's probability ``p`` (from a model whose own cut is at ``threshold``)
is read as the evidence ``logit(p) - logit(threshold)`` for "together". The forward (filtering)
step: the prior of this frame is last frame's posterior passed through the switch,
``q' = (1 - h) q + h (1 - q)``, and the posterior log-odds are the prior's log-odds plus the
evidence. The output is a probability again, ``sigmoid(posterior log-odds + logit(threshold))``,
so the model's own cut at ``threshold`` applies unchanged; with no history it is ``p`` itself.

Why beside the exponential filter (``pair_filter``): a prior never gets stronger than
``logit(1 - h)``, so a frame whose evidence is strong flips the pair at once, while weak evidence
leans on the past. An exponential filter with a long memory needs several frames to follow a group
that really changed; that lost most on data whose groups change more often than the validation
data's (Cocktail Party, trained and validated on SALSA).

``memory`` is the same knob as the exponential filter's: ``h = (1 - memory) / 2``, the chain's
correlation between frames (memory 0: h = 1/2, the prior is always even, the single-frame method;
memory = exp(-dt / tau): a switching rate of 1 / (2 tau) per second). A person new to the stream
(or back after a miss) starts without history, as in ``pair_filter``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from services.grouper.temporal.pair_filter import carried_over, checked_scores

# Probabilities are kept this far from 0 and 1 before taking log-odds (a network's 0 or 1 would
# otherwise be infinite evidence and freeze the pair).
PROBABILITY_FLOOR = 1e-6


def log_odds(p: np.ndarray | float) -> np.ndarray:
    q = np.clip(np.asarray(p, dtype=np.float64), PROBABILITY_FLOOR, 1.0 - PROBABILITY_FLOOR)
    out: np.ndarray = np.log(q) - np.log1p(-q)
    return out


def _sigmoid(x: np.ndarray) -> np.ndarray:
    out: np.ndarray = 0.5 * (1.0 + np.tanh(0.5 * x))  # no overflow warning for large |x|
    return out


class SwitchingPairFilter:
    """Filtered (n, n) link probabilities over a stream; ``reset`` forgets the past (a stream break)."""

    def __init__(self, threshold: float) -> None:
        if not 0.0 < threshold < 1.0:
            raise ValueError(f"switching filter: the model's threshold must be in (0, 1), got {threshold!r}")
        self.threshold_log_odds = float(log_odds(threshold))
        self._ids: list[str] = []
        self._posterior = np.zeros((0, 0))  # log-odds of "together", centred on the threshold

    def reset(self) -> None:
        self._ids, self._posterior = [], np.zeros((0, 0))

    def update(self, ids: Sequence[str], scores: np.ndarray, memory: float) -> np.ndarray:
        """The filtered probabilities for this frame (rows and columns in ``ids`` order)."""
        ids, current = checked_scores(ids, scores)
        evidence = log_odds(current) - self.threshold_log_odds
        posterior = evidence
        both, past = carried_over(self._ids, self._posterior, ids)
        if memory > 0.0 and both.any():
            switch = 0.5 * (1.0 - memory)
            q = _sigmoid(past)
            prior = log_odds((1.0 - switch) * q + switch * (1.0 - q))
            posterior = np.where(both, evidence + prior, evidence)
        np.fill_diagonal(posterior, 0.0)
        self._ids, self._posterior = ids, posterior
        # without history, exactly the model's own values (not their round trip through log-odds)
        out: np.ndarray = np.where(both & (memory > 0.0), _sigmoid(posterior + self.threshold_log_odds), current)
        np.fill_diagonal(out, 0.0)
        return out
