"""Evaluation protocols: how annotated frames are split into training, validation and test parts.

- ``paper``: GROWL's protocol, a random 60/40 split of frames, repeated over seeds. Neighbouring
  frames of a 3-s sequence land on both sides, so it is **temporally leaky**; it exists only to
  compare with the paper. Validation is a random 20 % of the training part.
- ``temporal``: contiguous blocks, 60 % train, 20 % validation, 20 % test, in frame order.
- ``folds5``: DANTE's five contiguous folds. Each fold is the test part once; validation is half a
  fold on each side of it (one whole adjacent fold at the ends); the rest trains.
- ``cross``: train on other files (``--train``), test on ``--data``; validation is the last
  contiguous 20 % of the training frames.
"""

from __future__ import annotations

import random
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from common.scene import Frame

PROTOCOLS = ("paper", "temporal", "folds5", "cross")


@dataclass(frozen=True)
class Split:
    """One train/validation/test split. ``name`` says which seed or fold it is."""

    name: str
    train: list[Frame]
    validation: list[Frame]
    test: list[Frame]


def temporal_holdout(frames: Sequence[Frame], fraction: float = 0.2) -> tuple[list[Frame], list[Frame]]:
    """Split off the last contiguous ``fraction`` of frames as validation (at least one frame)."""
    frames = list(frames)
    if len(frames) < 2:
        return frames, []
    n_val = max(1, int(round(len(frames) * fraction)))
    return frames[:-n_val], frames[-n_val:]


def paper_splits(frames: Sequence[Frame], seeds: int = 5, train_fraction: float = 0.6) -> list[Split]:
    splits = []
    for seed in range(seeds):
        order = list(range(len(frames)))
        random.Random(seed).shuffle(order)
        n_train = int(round(train_fraction * len(frames)))
        train_idx = order[:n_train]
        test_idx = sorted(order[n_train:])
        n_val = max(1, int(round(0.2 * len(train_idx))))
        val_idx = sorted(train_idx[:n_val])
        fit_idx = sorted(train_idx[n_val:])
        splits.append(
            Split(
                f"seed{seed}",
                [frames[i] for i in fit_idx],
                [frames[i] for i in val_idx],
                [frames[i] for i in test_idx],
            )
        )
    return splits


def temporal_split(frames: Sequence[Frame]) -> list[Split]:
    n = len(frames)
    a, b = int(round(0.6 * n)), int(round(0.8 * n))
    frames = list(frames)
    return [Split("temporal", frames[:a], frames[a:b], frames[b:])]


def fold_bounds(n: int, k: int = 5) -> list[tuple[int, int]]:
    edges = [round(i * n / k) for i in range(k + 1)]
    return [(edges[i], edges[i + 1]) for i in range(k)]


def folds5_splits(frames: Sequence[Frame], k: int = 5) -> list[Split]:
    frames = list(frames)
    bounds = fold_bounds(len(frames), k)
    splits = []
    for f, (lo, hi) in enumerate(bounds):
        if f == 0:
            val = set(range(*bounds[1]))
        elif f == k - 1:
            val = set(range(*bounds[k - 2]))
        else:
            prev_lo, prev_hi = bounds[f - 1]
            next_lo, next_hi = bounds[f + 1]
            val = set(range((prev_lo + prev_hi) // 2, prev_hi)) | set(range(next_lo, (next_lo + next_hi) // 2))
        test = set(range(lo, hi))
        train = [i for i in range(len(frames)) if i not in test and i not in val]
        splits.append(
            Split(
                f"fold{f}",
                [frames[i] for i in train],
                [frames[i] for i in sorted(val)],
                [frames[i] for i in range(lo, hi)],
            )
        )
    return splits


def cross_split(train_frames: Sequence[Frame], test_frames: Sequence[Frame]) -> list[Split]:
    fit, val = temporal_holdout(train_frames)
    return [Split("cross", fit, val, list(test_frames))]


def make_splits(
    protocol: str,
    frames: Sequence[Frame],
    train_frames: Sequence[Frame] | None = None,
    seeds: int = 5,
) -> list[Split]:
    """All splits of ``protocol``; ``ValueError`` explains a wrong combination."""
    if protocol == "paper":
        return paper_splits(frames, seeds)
    if protocol == "temporal":
        return temporal_split(frames)
    if protocol == "folds5":
        return folds5_splits(frames)
    if protocol == "cross":
        if not train_frames:
            raise ValueError("protocol 'cross' needs --train FILE (the frames to train on)")
        return cross_split(train_frames, frames)
    raise ValueError(f"unknown protocol '{protocol}' (known: {', '.join(PROTOCOLS)})")


COPY_TOLERANCE_M = (
    0.2  # twins of a dataset agree to a few centimetres (310 of cocktail_party's 320 frames match its DANTE copy at 0.2 m)
)


class CopyFinder:
    """Finds whether a frame is a copy of one of ``frames``: every person of it stands within
    ``tolerance`` metres of a person of one of them (which may have a few more people), whatever the
    ids, angles or time stamps. Frames of fewer than 3 people are never called copies."""

    def __init__(self, frames: Sequence[Frame], tolerance: float = COPY_TOLERANCE_M) -> None:
        self.tolerance = tolerance
        by_size: dict[int, list[np.ndarray]] = {}
        for f in frames:
            if len(f):
                by_size.setdefault(len(f), []).append(f.positions())
        self.by_size = {n: np.stack(ps) for n, ps in by_size.items()}  # n -> (m, n, 2)

    def is_copy(self, frame: Frame) -> bool:
        if len(frame) < 3:
            return False
        pos = frame.positions()  # (k, 2)
        for n, cand in self.by_size.items():
            if n < len(frame):
                continue
            d = np.linalg.norm(cand[:, None, :, :] - pos[None, :, None, :], axis=-1)  # (m, k, n)
            if np.any(d.min(axis=2).max(axis=1) <= self.tolerance):
                return True
        return False


def with_auxiliary_training(splits: Sequence[Split], auxiliary: Sequence[Frame], repeat: int = 1) -> list[Split]:
    """Each split with ``auxiliary`` frames (other datasets) added to its training part, and its own
    training frames repeated ``repeat`` times so a small target set is not drowned by a large one.

    Validation and test parts are unchanged: every choice is still made on the target's own
    validation frames. ``ValueError`` if an auxiliary frame is a copy of a validation or test frame
    (``CopyFinder``), so neither the evaluated dataset nor a twin of it can leak into its evaluation.
    """
    if repeat < 1:
        raise ValueError(f"the target's training frames must be repeated at least once, got {repeat}")
    auxiliary = list(auxiliary)
    finder = CopyFinder(auxiliary)
    checked: set[int] = set()
    out = []
    for split in splits:
        for part, frames in (("validation", split.validation), ("test", split.test)):
            for f in frames:
                if id(f) in checked:
                    continue
                checked.add(id(f))
                if finder.is_copy(f):
                    raise ValueError(
                        f"auxiliary training data contains a copy of {part} frame '{f.frame}' of split "
                        f"{split.name} (everyone within {finder.tolerance} m): the evaluated dataset, or a "
                        "twin of it, is among the auxiliary files"
                    )
        out.append(Split(split.name, list(split.train) * repeat + auxiliary, split.validation, split.test))
    return out
