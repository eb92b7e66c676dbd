"""Choosing the filter factor on validation streams only, and running test streams with it.

Each candidate ``memory`` of the method's filter (``MEMORY_GRID`` for the exponential filter of
co-membership, ``SWITCHING_MEMORY_GRID`` for the switching filter of link probabilities) is run over
every validation stream in time order (from a fresh filter per stream) and scored with Setti's F1 at
T = 2/3, the criterion the baselines are tuned by; the best wins, ties going to the smaller memory
(0, the single-frame method, is a candidate, so the temporal mode can always fall back to it). The
method's per-frame scores are computed once per frame and reused for every candidate.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from common.group_metric import TWO_THIRDS, score_frames
from common.scene import Frame, Group
from services.grouper.estimator import GroupEstimator
from services.grouper.temporal.frame_scores import FrameScorer
from services.grouper.temporal.stream import SWITCHING, TemporalGrouping, check_filter_kind

MEMORY_GRID = (0.0, 0.2, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)
# Switch probabilities per frame 1/2 (single frame), 0.4, 0.3, 0.2, 0.1, 0.05, 0.02, 0.01: the
# switching filter's prior is capped by its switch probability, so it can afford long memories.
SWITCHING_MEMORY_GRID = (0.0, 0.2, 0.4, 0.6, 0.8, 0.9, 0.96, 0.98)


def memory_grid(filter_kind: str) -> tuple[float, ...]:
    """The candidates for a filter of ``filter_kind``."""
    return SWITCHING_MEMORY_GRID if filter_kind == SWITCHING else MEMORY_GRID


def stream_scores(scorer: FrameScorer, streams: Sequence[Sequence[Frame]]) -> list[list[np.ndarray]]:
    """The method's per-frame pair scores of every frame of every stream (computed once, reused per candidate)."""
    return [[scorer.scores(f) for f in s] for s in streams]


def run_streams(
    estimator: GroupEstimator,
    streams: Sequence[Sequence[Frame]],
    memory: float,
    precomputed: list[list[np.ndarray]] | None = None,
    filter_kind: str | None = None,
) -> list[tuple[Group, ...]]:
    """Groups of every frame of every stream (streams concatenated in order), each stream from a fresh filter."""
    grouping = TemporalGrouping(estimator, memory, filter_kind=filter_kind)
    scores = precomputed if precomputed is not None else stream_scores(grouping.scorer, streams)
    out: list[tuple[Group, ...]] = []
    for stream, scores_of_stream in zip(streams, scores):
        grouping.reset()
        out.extend(grouping.step_scores(f.ids, s)[0] for f, s in zip(stream, scores_of_stream))
    return out


def choose_memory(
    estimator: GroupEstimator,
    validation_streams: Sequence[Sequence[Frame]],
    grid: Sequence[float] | None = None,
    filter_kind: str | None = None,
    precomputed: list[list[np.ndarray]] | None = None,
) -> tuple[float, dict[str, float]]:
    """The memory with the best validation F1 at T = 2/3, and that F1 for every candidate
    (``filter_kind``: default the method's, see ``stream.default_filter_kind``; ``grid``: default
    ``memory_grid`` of that filter; ``precomputed``: the method's scores of the validation frames)."""
    frames = [f for s in validation_streams for f in s]
    if not frames:
        return 0.0, {}
    scorer = FrameScorer(estimator)
    kind = check_filter_kind(filter_kind, scorer)
    grid = memory_grid(kind) if grid is None else grid
    scores = precomputed if precomputed is not None else stream_scores(scorer, validation_streams)
    truths = [f.groups for f in frames]
    table: dict[str, float] = {}
    best, best_f1 = 0.0, -1.0
    for memory in sorted(grid):
        f1 = score_frames(truths, run_streams(estimator, validation_streams, memory, scores, kind), TWO_THIRDS).f1
        table[f"{memory:g}"] = f1
        if f1 > best_f1 + 1e-12:
            best, best_f1 = memory, f1
    return best, table


def describe(memory: float, table: dict[str, Any], scorer: FrameScorer, filter_kind: str | None = None) -> dict[str, Any]:
    """JSON-able record of a choice."""
    return {
        "memory": memory,
        "validation_f1_by_memory": table,
        "filtered": "link probabilities" if scorer.probabilistic else "co-membership",
        "filter": check_filter_kind(filter_kind, scorer),
    }
