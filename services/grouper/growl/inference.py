"""Running a trained GROWL network on frames: pair probabilities and groups."""

from __future__ import annotations

from typing import Sequence

import numpy as np
import torch

from common.scene import Frame, Group, groups_from_labels
from services.grouper.growl import features
from services.grouper.growl.config import GrowlConfig
from services.grouper.growl.grouping import group_labels
from services.grouper.growl.model import GROWLNet


def build_net(config: GrowlConfig) -> GROWLNet:
    """A freshly initialised network for ``config``."""
    invariant = config.encoding == "invariant"
    return GROWLNet(
        node_dim=features.node_dim(config.encoding),
        hidden=config.hidden,
        pair_dim=features.PAIR_DIM,
        edge_messages=invariant,
        decoder_pairs=config.decoder_pairs,
        symmetric=config.symmetric,
    )


@torch.inference_mode()
def directed_probabilities(
    net: GROWLNet, config: GrowlConfig, scenes: Sequence[tuple[np.ndarray, np.ndarray]], batch_size: int = 64
) -> list[np.ndarray]:
    """Per scene, the ``(n, n)`` probability that i and j share a group as scored in the order (i, j)
    (diagonal 0). For a symmetric decoder the matrix is symmetric."""
    net.eval()
    out: list[np.ndarray] = []
    for start in range(0, len(scenes), batch_size):
        chunk = scenes[start : start + batch_size]
        batch = features.encode(chunk, config.encoding, config.radius)
        logits = net(batch.nodes, batch.adjacency, batch.pairs)
        prob = torch.sigmoid(logits).numpy()
        for k, (pos, _) in enumerate(chunk):
            n = len(pos)
            p = prob[k, :n, :n].astype(np.float64)
            np.fill_diagonal(p, 0.0)
            out.append(p)
    return out


def link_matrix(directed: np.ndarray, config: GrowlConfig) -> np.ndarray:
    """The symmetric matrix the grouping step thresholds. The paper keeps every directed edge predicted
    1, so a pair is linked if either order says so (max); otherwise the mean of both orders."""
    if config.grouping == "components" and not config.symmetric:
        return np.maximum(directed, directed.T)
    return 0.5 * (directed + directed.T)


def groups_from_probabilities(ids: Sequence[str], directed: np.ndarray, config: GrowlConfig, threshold: float) -> tuple[Group, ...]:
    labels = group_labels(link_matrix(directed, config), threshold, config.grouping)
    return groups_from_labels(list(ids), labels)


def predict_groups(
    net: GROWLNet, config: GrowlConfig, threshold: float, frames: Sequence[Frame]
) -> list[tuple[Group, ...]]:
    """Groups of each frame (its ``groups`` field is never read)."""
    scenes = [features.frame_arrays(f) for f in frames]
    probs = directed_probabilities(net, config, scenes)
    return [groups_from_probabilities(f.ids, p, config, threshold) for f, p in zip(frames, probs)]
