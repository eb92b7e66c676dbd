"""How sure a difference in Setti F1 between two predictions of the same frames is: a paired block
bootstrap over the test frames.

Why: a temporal mode that gains or loses 0.01 against the single-frame method on a test block of
a hundred frames may do so by chance. Both predictions are scored on the same frames, so the
frames are resampled together (paired), and neighbouring frames of a stream are alike (a group
stands for many frames), so they are resampled in blocks of consecutive frames within a stream
(a moving block bootstrap without overlap), never across a stream's end.

Setti's F1 over frames is the F1 of the mean precision and the mean recall (``group_metric``), so
each resample keeps per-frame precision and recall and recomputes the two means. Over several
runs (the folds of a protocol) the difference is the mean of the runs' differences, as the
protocol's F1 is the mean over runs; each run is resampled on its own.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from common.group_metric import score_frame

# Frames per block: a choice, not measured or tuned. Blocks only need to be longer than the run of
# frames that stay alike.
BLOCK_FRAMES = 10
RESAMPLES = 2000


@dataclass(frozen=True)
class PairedRun:
    """One run's per-frame (precision, recall) (n, 2) of predictions ``a`` and ``b`` of the same
    frames in stream order, and the lengths of its streams (summing to n)."""

    a: np.ndarray
    b: np.ndarray
    stream_lengths: tuple[int, ...]

    def __post_init__(self) -> None:
        n = sum(self.stream_lengths)
        if self.a.shape != (n, 2) or self.b.shape != (n, 2) or min(self.stream_lengths, default=1) < 1:
            raise ValueError(
                f"paired run: per-frame scores {self.a.shape} and {self.b.shape} must both be ({n}, 2) "
                f"for streams of {list(self.stream_lengths)} frames"
            )


@dataclass(frozen=True)
class Difference:
    """F1 of ``b`` minus F1 of ``a`` (mean over runs) and its bootstrap interval at ``level``."""

    difference: float
    low: float
    high: float
    level: float
    block_frames: int
    resamples: int

    def as_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in vars(self).items()}


def frame_precision_recall(
    truths: Sequence[Iterable[Sequence[str]]], predictions: Sequence[Iterable[Sequence[str]]], threshold: float
) -> np.ndarray:
    """(n, 2): each frame's Setti precision and recall at ``threshold``."""
    if len(truths) != len(predictions):
        raise ValueError(f"{len(truths)} ground-truth frames but {len(predictions)} predicted frames")
    scores = [score_frame(t, p, threshold) for t, p in zip(truths, predictions)]
    return np.array([[s.precision, s.recall] for s in scores], dtype=np.float64).reshape(-1, 2)


def f1_of_means(pr: np.ndarray, counts: np.ndarray | None = None) -> np.ndarray:
    """F1 of the mean precision and recall of the frames ``pr`` (n, 2): one value, or with
    ``counts`` (r, n) (how often each frame is drawn in each of r resamples) one per resample."""
    mean = pr.mean(axis=0) if counts is None else (counts @ pr) / np.maximum(counts.sum(axis=1), 1)[:, None]
    p, r = mean[..., 0], mean[..., 1]
    out: np.ndarray = np.where(p + r > 0, 2.0 * p * r / np.where(p + r > 0, p + r, 1.0), 0.0)
    return out


def block_counts(stream_lengths: Sequence[int], block_frames: int, resamples: int, rng: np.random.Generator) -> np.ndarray:
    """(resamples, n) how often each frame is drawn: each stream is cut into consecutive blocks of
    ``block_frames`` (the last one shorter), and as many blocks as there are are drawn with
    replacement from all of them."""
    if block_frames < 1:
        raise ValueError(f"block_frames must be >= 1, got {block_frames}")
    starts, ends, offset = [], [], 0
    for length in stream_lengths:
        for s in range(0, length, block_frames):
            starts.append(offset + s)
            ends.append(offset + min(s + block_frames, length))
        offset += length
    blocks = len(starts)
    membership = np.zeros((blocks, offset), dtype=np.int64)
    for k, (s, e) in enumerate(zip(starts, ends)):
        membership[k, s:e] = 1
    drawn = rng.integers(0, blocks, size=(resamples, blocks))
    times = np.zeros((resamples, blocks), dtype=np.int64)
    np.add.at(times, (np.arange(resamples)[:, None], drawn), 1)
    counts: np.ndarray = times @ membership
    return counts


def paired_difference(
    runs: Sequence[PairedRun],
    block_frames: int = BLOCK_FRAMES,
    resamples: int = RESAMPLES,
    level: float = 0.95,
    seed: int = 0,
) -> Difference:
    """The mean over ``runs`` of F1(b) - F1(a), with a percentile interval from a paired block bootstrap."""
    if not runs:
        raise ValueError("paired difference: no runs")
    if not 0.0 < level < 1.0:
        raise ValueError(f"paired difference: level must be in (0, 1), got {level!r}")
    rng = np.random.default_rng(seed)
    observed, resampled = 0.0, np.zeros(resamples)
    for run in runs:
        observed += float(f1_of_means(run.b) - f1_of_means(run.a))
        counts = block_counts(run.stream_lengths, block_frames, resamples, rng)
        resampled += f1_of_means(run.b, counts) - f1_of_means(run.a, counts)
    observed, resampled = observed / len(runs), resampled / len(runs)
    tail = 100.0 * (1.0 - level) / 2.0
    low, high = np.percentile(resampled, [tail, 100.0 - tail])
    return Difference(observed, float(low), float(high), level, block_frames, resamples)
