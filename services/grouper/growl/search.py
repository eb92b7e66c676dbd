"""Hyperparameter search over the paper's grid, chosen by cross-validation on the training part only.

The grid (GROWL's Feb 2021 search, docs/REFERENCES.md §1.3): embedding width 2–20 and epochs 10–50 in
steps of 5, then 50–250 in steps of 50. The training frames are cut into ``folds`` contiguous blocks;
each block in turn is validation and the rest trains. Every epoch budget is read off one run per
(width, fold) — a shorter run is exactly a prefix of a longer one with the same seed — so the cost
is ``len(widths) * folds`` trainings of ``max(epochs)`` epochs. Test frames are never seen.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from common.scene import Frame
from services.grouper.growl.config import GrowlConfig
from services.grouper.growl.training import train

PAPER_WIDTHS = (2, 5, 10, 15, 20)
PAPER_EPOCHS = tuple(range(10, 51, 5)) + (100, 150, 200, 250)


@dataclass
class SearchResult:
    hidden: int
    epochs: int
    score: float  # mean over folds of (F1@2/3 + F1@1) / 2 on the validation blocks
    table: dict[tuple[int, int], float]  # (hidden, epochs) -> score

    def config(self, base: GrowlConfig) -> GrowlConfig:
        return replace(base, hidden=self.hidden, epochs=self.epochs)


def contiguous_folds(frames: Sequence[Frame], k: int) -> list[tuple[list[Frame], list[Frame]]]:
    """``k`` (train, validation) pairs: each contiguous block of frames is validation once."""
    frames = list(frames)
    if k < 2 or len(frames) < 2 * k:
        raise ValueError(f"cross-validation needs k >= 2 and at least {2 * k} frames (got k={k}, {len(frames)} frames)")
    edges = [round(i * len(frames) / k) for i in range(k + 1)]
    return [(frames[: edges[i]] + frames[edges[i + 1] :], frames[edges[i] : edges[i + 1]]) for i in range(k)]


def grid_search(
    base: GrowlConfig,
    frames: Sequence[Frame],
    widths: Sequence[int] = PAPER_WIDTHS,
    epochs: Sequence[int] = PAPER_EPOCHS,
    folds: int = 3,
    seed: int = 0,
    log: Callable[[str], None] | None = None,
) -> SearchResult:
    """Best (embedding width, epochs) for ``base`` by ``folds``-fold contiguous cross-validation.

    Checkpoint selection is switched off during the search (the epoch budget is what is searched);
    the link threshold is still chosen on each validation block when ``base.threshold`` is None.
    With ``base.members`` > 1 every member's validation rows count: the search tunes one member.
    """
    epochs = sorted({int(e) for e in epochs})
    if not epochs or epochs[0] < 1 or not widths:
        raise ValueError("grid_search needs at least one width and epoch budgets >= 1")
    table: dict[tuple[int, int], list[float]] = {}
    for hidden in widths:
        cfg = replace(base, hidden=int(hidden), select_checkpoint=False)
        for f, (fit, val) in enumerate(contiguous_folds(frames, folds)):
            result = train(cfg, fit, val, seed=seed, epochs=epochs[-1], eval_epochs=epochs)
            for row in result.history:
                if row["epoch"] in epochs and "f1_t23" in row:
                    table.setdefault((int(hidden), int(row["epoch"])), []).append(0.5 * (row["f1_t23"] + row["f1_t1"]))
            if log:
                log(f"search width {hidden} fold {f}: done ({result.seconds:.1f} s)")
    means = {key: float(np.mean(v)) for key, v in table.items()}
    # ties: the smaller model, then fewer epochs
    (hidden, n_epochs), score = max(means.items(), key=lambda kv: (round(kv[1], 6), -kv[0][0], -kv[0][1]))
    return SearchResult(hidden, n_epochs, score, means)
