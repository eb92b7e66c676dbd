"""Running a trained GROWL network on frames: pair probabilities and groups.

Configurations whose network sees pair distances over a radius message graph (``best``) are run
sparsely: only pairs within ``PAIR_CUTOFF`` metres are scored, the rest get probability 0. For the
bundled model, on every frame of the four shared datasets and on 90 random crowds of 50-200 people,
this gives the same groups as the dense pass at every threshold of the validation grid
(``python -m benchmarks.check_growl_sparse --cutoffs 4 5 6``: a 4 m cut-off would change one crowd
at the model's threshold, 5 and 6 m none; tests/test_growl_sparse.py checks a sample). The dense
pass stays for training and for the raw-coordinate configurations.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from common.scene import Frame, Group, groups_from_labels
from services.grouper.growl import features
from services.grouper.growl.config import GrowlConfig
from services.grouper.growl.grouping import group_labels
from services.grouper.growl.model import GROWLNet

EDGE_HIDDEN = 16  # width of one network's message edge code


def build_net(config: GrowlConfig) -> GROWLNet:
    """A freshly initialised network for ``config``; with ``config.members`` > 1 the merged
    ensemble's shape (every width times ``members``, see ``ensemble.merge_members``)."""
    if config.members < 1:
        raise ValueError(f"GROWL configuration members={config.members}: needs at least 1 network")
    invariant = config.encoding == "invariant"
    return GROWLNet(
        node_dim=features.node_dim(config.encoding),
        hidden=config.hidden * config.members,
        pair_dim=features.PAIR_DIM,
        edge_messages=invariant,
        decoder_pairs=config.decoder_pairs,
        symmetric=config.symmetric,
        edge_hidden=EDGE_HIDDEN * config.members,
        triplet_hidden=config.triplet_hidden * config.members,
    )


# Sparse inference: pairs farther apart than this are given probability 0 and never scored. It is
# the feature distance cap: beyond it the network's distance inputs no longer change, and no
# annotated group pair in the shared datasets is more than 4.9 m apart (SALSA's widest groups).
PAIR_CUTOFF = features.DISTANCE_CAP


def sparse_cutoff(config: GrowlConfig) -> float | None:
    """The pair cut-off for sparse inference under ``config``, or ``None`` for the dense path.

    Sparse only where the network sees pair distances (invariant encoding with decoder pair
    features) and aggregates over a radius graph inside the cut-off; the raw-coordinate models have
    no notion of distance, so nothing says their far pairs score low.
    """
    if config.encoding != "invariant" or not config.decoder_pairs or config.radius is None:
        return None
    if config.radius > PAIR_CUTOFF or config.radius >= features.DISTANCE_CAP:
        return None
    return PAIR_CUTOFF


@torch.inference_mode()
def directed_probabilities(
    net: GROWLNet,
    config: GrowlConfig,
    scenes: Sequence[tuple[np.ndarray, np.ndarray]],
    batch_size: int = 64,
    cutoff: float | str | None = "auto",
) -> list[np.ndarray]:
    """Per scene, the ``(n, n)`` probability that i and j share a group as scored in the order (i, j)
    (diagonal 0). For a symmetric decoder the matrix is symmetric.

    ``cutoff="auto"`` scores only pairs within ``sparse_cutoff(config)`` metres (the rest get 0) when
    the configuration allows it; ``None`` forces the dense pass, a number sets the cut-off.
    """
    if net.training:  # (a recursive eval() per call costs ~0.1 ms, a tenth of the 18-person budget)
        net.eval()
    if cutoff == "auto":
        cutoff = sparse_cutoff(config)
    if cutoff is not None:
        return _sparse_probabilities(net, config, scenes, float(cutoff), batch_size)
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


def _sparse_probabilities(
    net: GROWLNet, config: GrowlConfig, scenes: Sequence[tuple[np.ndarray, np.ndarray]], cutoff: float, batch_size: int
) -> list[np.ndarray]:
    if config.radius is None:
        raise ValueError("sparse GROWL inference needs a radius message graph")
    out: list[np.ndarray] = []
    for start in range(0, len(scenes), batch_size):
        chunk = scenes[start : start + batch_size]
        batch = features.encode_sparse(chunk, config.encoding, config.radius, cutoff, triplets=config.triplet_hidden > 0)
        logits = net.forward_pairs(batch.nodes, batch.pair_index, batch.pairs, batch.reverse, batch.edges, batch.triplets)
        prob = torch.sigmoid(logits).numpy().astype(np.float64)
        index = batch.pair_index.numpy()
        for k, (pos, _) in enumerate(chunk):
            lo, hi, base = batch.pair_offsets[k], batch.pair_offsets[k + 1], batch.node_offsets[k]
            p = np.zeros((len(pos), len(pos)))
            p[index[0, lo:hi] - base, index[1, lo:hi] - base] = prob[lo:hi]
            out.append(p)
    return out


def link_matrix(directed: np.ndarray, config: GrowlConfig) -> np.ndarray:
    """The symmetric matrix the grouping step thresholds. The paper keeps every directed edge predicted
    1, so a pair is linked if either order says so (max); otherwise the mean of both orders."""
    if config.grouping == "components" and not config.symmetric:
        return np.maximum(directed, directed.T)
    return 0.5 * (directed + directed.T)


def groups_from_probabilities(
    ids: Sequence[str], directed: np.ndarray, config: GrowlConfig, threshold: float
) -> tuple[Group, ...]:
    labels = group_labels(link_matrix(directed, config), threshold, config.grouping)
    return groups_from_labels(list(ids), labels)


def predict_groups(net: GROWLNet, config: GrowlConfig, threshold: float, frames: Sequence[Frame]) -> list[tuple[Group, ...]]:
    """Groups of each frame (its ``groups`` field is never read)."""
    scenes = [features.frame_arrays(f) for f in frames]
    probs = directed_probabilities(net, config, scenes)
    return [groups_from_probabilities(f.ids, p, config, threshold) for f, p in zip(frames, probs)]
