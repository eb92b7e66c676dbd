"""Fitting a GROWL network: mini-batches of frames, several epochs, fixed seed, validation-only choices.

Unlike the published code (100 Adam steps on one frame, then the next, docs/REFERENCES.md §1.4), every
epoch visits all training frames in a fresh random order in mini-batches of padded frames. The
encoder's graph is the observable one from ``features`` — never the ground-truth groups.
"""

from __future__ import annotations

import copy
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from common.group_metric import TWO_THIRDS, score_frames
from common.scene import Frame
from services.grouper.growl import features
from services.grouper.growl.config import CHECKPOINT_CRITERIA, GrowlConfig
from services.grouper.growl.ensemble import merge_members
from services.grouper.growl.inference import build_net, directed_probabilities, groups_from_probabilities
from services.grouper.growl.model import GROWLNet

THRESHOLD_GRID = tuple(round(float(t), 2) for t in np.arange(0.05, 0.96, 0.05))


@dataclass
class TrainResult:
    net: GROWLNet
    threshold: float
    epoch: int  # the epoch kept (1-based)
    validation: dict[str, float] = field(default_factory=dict)  # F1 at T=2/3 and T=1 on validation
    history: list[dict[str, float]] = field(default_factory=list)
    seconds: float = 0.0
    members: list[dict[str, Any]] = field(default_factory=list)  # per member of an ensemble: seed, epoch, threshold, validation


class ProgressBar:
    """A one-line text progress bar on stderr (no dependency)."""

    def __init__(self, total: int, enabled: bool = True, width: int = 30) -> None:
        self.total, self.enabled, self.width, self.start = total, enabled, width, time.time()

    def update(self, done: int, note: str = "") -> None:
        if not self.enabled:
            return
        filled = int(self.width * done / max(self.total, 1))
        bar = "#" * filled + "." * (self.width - filled)
        elapsed = time.time() - self.start
        sys.stderr.write(f"\r[{bar}] {done}/{self.total} {elapsed:5.1f}s {note}")
        if done >= self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def pair_loss(logits: torch.Tensor, labels: torch.Tensor, valid: torch.Tensor, kind: str) -> torch.Tensor:
    """Loss over valid ordered pairs.

    ``bce``: mean BCE over positives and all negatives (negative injection). ``balanced``: the
    positive and negative means weighted equally, so many negatives cannot drown the positives.
    ``positives``: BCE over positive pairs only (no negative injection).
    """
    per_pair = F.binary_cross_entropy_with_logits(logits, labels, reduction="none")
    pos = valid & (labels > 0.5)
    neg = valid & (labels <= 0.5)
    if kind == "bce":
        return per_pair[valid].mean()
    if kind == "positives":
        return per_pair[pos].mean() if pos.any() else logits.sum() * 0.0
    if kind == "balanced":
        terms = [per_pair[m].mean() for m in (pos, neg) if m.any()]
        if not terms:
            raise ValueError("balanced loss: the batch has no valid pairs")
        return sum(terms[1:], terms[0]) / len(terms)
    raise ValueError(f"unknown loss '{kind}'")


def batch_labels(batch: features.FrameBatch) -> torch.Tensor:
    """The training target of ``batch``: present only when ``features.encode`` was given labels."""
    if batch.labels is None:
        raise ValueError("this batch has no same-group labels: encode it with labels to compute a loss")
    return batch.labels


def smoothed_argmax(values: Sequence[float], window: int) -> int:
    """Index of the highest mean of ``values[i - window : i + window + 1]`` (cut at the ends), the
    first one on ties; ``window`` = 0 is the plain argmax."""
    smoothed = [float(np.mean(values[max(0, i - window) : i + window + 1])) for i in range(len(values))]
    best = 0
    for i, value in enumerate(smoothed):
        if value > smoothed[best] + 1e-12:
            best = i
    return best


def validation_scores(
    net: GROWLNet, config: GrowlConfig, frames: Sequence[Frame], thresholds: Sequence[float]
) -> tuple[float, dict[str, float]]:
    """Best threshold among ``thresholds`` by mean of F1@2/3 and F1@1 on ``frames``, and its scores.

    With ``config.threshold_window`` = w > 0 that mean is first averaged over the w neighbouring
    thresholds on each side: a small validation part (CoffeeBreak folds hold about 24 frames) gives a
    jagged curve whose highest point can be a spike beside a cliff."""
    if config.threshold_window < 0:
        raise ValueError(f"threshold_window={config.threshold_window}: must be >= 0 (neighbouring thresholds on each side)")
    scenes = [features.frame_arrays(f) for f in frames]
    probs = directed_probabilities(net, config, scenes)
    truths = [f.groups for f in frames]
    keys, scores = [], []
    for t in thresholds:
        pred = [groups_from_probabilities(f.ids, p, config, t) for f, p in zip(frames, probs)]
        f23 = score_frames(truths, pred, TWO_THIRDS).f1
        f1 = score_frames(truths, pred, 1.0).f1
        keys.append(0.5 * (f23 + f1))
        scores.append({"f1_t23": f23, "f1_t1": f1})
    best = smoothed_argmax(keys, config.threshold_window)
    return float(thresholds[best]), scores[best]


@torch.no_grad()
def validation_loss(net: GROWLNet, config: GrowlConfig, frames: Sequence[Frame], batch_size: int = 64) -> float:
    """The training loss (``config.loss``) on the validation frames' pairs, frame-weighted mean over
    batches of un-augmented frames: what ``select_by="loss"`` minimises."""
    was_training = net.training
    net.eval()
    total, count = 0.0, 0
    for start in range(0, len(frames), batch_size):
        chunk = frames[start : start + batch_size]
        scenes = [features.frame_arrays(f) for f in chunk]
        batch = features.encode(scenes, config.encoding, config.radius, [f.same_group_matrix() for f in chunk])
        logits = net(batch.nodes, batch.adjacency, batch.pairs)
        total += float(pair_loss(logits, batch_labels(batch), batch.pair_mask, config.loss)) * len(chunk)
        count += len(chunk)
    net.train(was_training)
    return total / max(count, 1)


def candidate_thresholds(config: GrowlConfig) -> tuple[float, ...]:
    """The link thresholds validation chooses among: the grid, or the configuration's fixed one."""
    return THRESHOLD_GRID if config.threshold is None else (config.threshold,)


def unvalidated_threshold(config: GrowlConfig) -> float:
    """The threshold kept without validation frames: the configuration's, else 0.5."""
    return 0.5 if config.threshold is None else config.threshold


def planned_epochs(config: GrowlConfig, n_frames: int, max_steps: int = 0) -> int:
    """Epochs ``train`` runs on ``n_frames`` training frames: the configuration's, raised until
    ``config.min_steps`` optimiser steps run, then capped near ``max_steps`` (> 0) steps."""
    epochs = config.epochs
    batches_per_epoch = max(1, -(-n_frames // config.batch_size))
    if config.min_steps and epochs * batches_per_epoch < config.min_steps:
        epochs = -(-config.min_steps // batches_per_epoch)
    if max_steps > 0 and epochs * batches_per_epoch > max_steps:
        epochs = max(1, -(-max_steps // batches_per_epoch))
    return epochs


def planned_steps(config: GrowlConfig, n_frames: int, max_steps: int = 0) -> int:
    """Optimiser steps ``train`` runs on ``n_frames`` frames (see ``planned_epochs``)."""
    return planned_epochs(config, n_frames, max_steps) * max(1, -(-n_frames // config.batch_size))


def train(
    config: GrowlConfig,
    train_frames: Sequence[Frame],
    validation: Sequence[Frame] = (),
    seed: int = 0,
    progress: bool = False,
    epochs: int | None = None,
    eval_epochs: Sequence[int] = (),
    max_steps: int = 0,
) -> TrainResult:
    """Train a network for ``config`` on ``train_frames``.

    With ``config.members`` = K > 1, K single networks are trained with seeds
    ``seed*K ... seed*K + K-1`` (so consecutive seeds share no member), each keeping its own
    checkpoint, and merged into one network (``ensemble.merge_members``) whose threshold is chosen on
    ``validation``. ``history`` then holds the members' rows one after another, each with its ``member``.

    ``validation`` frames are the only frames used to choose the threshold (``config.threshold is
    None``) and the checkpoint (``config.select_checkpoint``); without them the last epoch and 0.5
    (or the configured threshold) are kept. ``eval_epochs`` adds validation scores to ``history`` at
    those epochs (a hyperparameter search reads every epoch budget off one run: a shorter run is
    exactly a prefix of a longer one with the same seed). ``max_steps`` (> 0) caps the epochs so
    that about that many optimiser steps run (at least one epoch): a large training set (auxiliary
    datasets) then gets the same optimisation budget as a small one, not a multiple of it.
    """
    if not train_frames:
        raise ValueError("GROWL training needs at least one training frame")
    if config.members > 1:

        def run(member_config: GrowlConfig, member_seed: int) -> TrainResult:
            return train(member_config, train_frames, validation, member_seed, progress, epochs, eval_epochs, max_steps)

        return _train_members(config, validation, seed, run)
    if config.select_by not in CHECKPOINT_CRITERIA:
        raise ValueError(f"unknown checkpoint criterion select_by='{config.select_by}' (known: {', '.join(CHECKPOINT_CRITERIA)})")
    t0 = time.time()
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    if epochs is None:  # an explicit epoch count wins over min_steps
        epochs = planned_epochs(config, len(train_frames), max_steps)
    net = build_net(config)
    optimiser = torch.optim.Adam(net.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    # with config.ema, validation and the returned model use an exponential moving average of the
    # weights: a smoother model than any single step, so the checkpoint choice on a few dozen
    # validation frames matters less
    averaged = copy.deepcopy(net) if config.ema > 0 else net
    data = [(f.positions(), f.orientations(), f.same_group_matrix()) for f in train_frames]
    validation = list(validation)
    thresholds = candidate_thresholds(config)
    fixed_threshold = unvalidated_threshold(config)
    bar = ProgressBar(epochs, progress)
    best_key, best_state, best_epoch, best_thr, best_val = -math.inf, None, epochs, fixed_threshold, {}
    history: list[dict[str, float]] = []
    for epoch in range(1, epochs + 1):
        net.train()
        order = rng.permutation(len(data))
        total, batches = 0.0, 0
        for start in range(0, len(order), config.batch_size):
            idx = order[start : start + config.batch_size]
            scenes, labels = [], []
            for i in idx:
                pos, theta, same = data[i]
                if config.augment:
                    pos, theta = features.augment(pos, theta, rng, config.jitter)
                scenes.append((pos, theta))
                labels.append(same)
            batch = features.encode(scenes, config.encoding, config.radius, labels)
            logits = net(batch.nodes, batch.adjacency, batch.pairs)
            loss = pair_loss(logits, batch_labels(batch), batch.pair_mask, config.loss)
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            if averaged is not net:
                with torch.no_grad():
                    for avg, p in zip(averaged.parameters(), net.parameters()):
                        avg.lerp_(p, 1.0 - config.ema)
            total += float(loss.detach())
            batches += 1
        row = {"epoch": epoch, "loss": total / max(batches, 1)}
        last = epoch == epochs
        if validation and (config.select_checkpoint or last or epoch in eval_epochs):
            thr, val = validation_scores(averaged, config, validation, thresholds)
            row.update(val)
            row["threshold"] = thr
            key = 0.5 * (val["f1_t23"] + val["f1_t1"])
            if config.select_by == "loss":
                row["validation_loss"] = validation_loss(averaged, config, validation)
                key = -row["validation_loss"]
            if (config.select_checkpoint and key > best_key + 1e-12) or (not config.select_checkpoint and last):
                best_key, best_state, best_epoch, best_thr, best_val = key, copy.deepcopy(averaged.state_dict()), epoch, thr, val
        history.append(row)
        note = f"loss {row['loss']:.4f}" + (f" val {row['f1_t23']:.3f}/{row['f1_t1']:.3f}" if "f1_t23" in row else "")
        bar.update(epoch, note)
    net = averaged
    if best_state is not None:
        net.load_state_dict(best_state)
    else:
        best_epoch = epochs
    net.eval()
    return TrainResult(net, best_thr, best_epoch, best_val, history, time.time() - t0)


def _train_members(
    config: GrowlConfig, validation: Sequence[Frame], seed: int, run: Callable[[GrowlConfig, int], TrainResult]
) -> TrainResult:
    """``config.members`` networks from ``run(single_config, member_seed)``, merged into one whose
    threshold is chosen on ``validation`` (see ``train``)."""
    t0 = time.time()
    single = replace(config, members=1)
    seeds = [seed * config.members + k for k in range(config.members)]
    results = [run(single, s) for s in seeds]
    merged = merge_members([r.net for r in results], build_net(config))
    validation = list(validation)
    if validation:
        threshold, scores = validation_scores(merged, config, validation, candidate_thresholds(config))
    else:
        threshold, scores = unvalidated_threshold(config), {}
    history = [{**row, "member": k} for k, r in enumerate(results) for row in r.history]
    epoch = max(r.epoch for r in results)  # the longest member's kept epoch
    members = [
        {"seed": s, "epoch": r.epoch, "threshold": r.threshold, "validation": r.validation} for s, r in zip(seeds, results)
    ]
    return TrainResult(merged, threshold, epoch, scores, history, time.time() - t0, members)
