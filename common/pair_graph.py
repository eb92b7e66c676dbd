"""Turning pairwise same-group decisions into groups: connected components of the pair graph.

Used wherever a method (or a scorer) gets pair labels rather than a partition, so that groups are a
proper clustering (docs/REFERENCES.md §1.10, §7.2) and not GROWL's order-dependent star labelling.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from common.scene import Group, groups_from_labels


def connected_components(adjacency: np.ndarray) -> np.ndarray:
    """Component label per node of an undirected graph.

    Args:
        adjacency: (n, n) bool or 0/1 array; an edge in either direction links the pair.

    Returns:
        (n,) int64 labels 0..k-1, numbered in order of each component's smallest node index.
    """
    adj = np.asarray(adjacency).astype(bool)
    n = adj.shape[0]
    if adj.shape != (n, n):
        raise ValueError(f"adjacency must be square, got shape {adj.shape}")
    adj = adj | adj.T
    labels = np.full(n, -1, dtype=np.int64)
    next_label = 0
    for start in range(n):
        if labels[start] >= 0:
            continue
        labels[start] = next_label
        frontier = np.array([start])
        while frontier.size:
            reached = np.flatnonzero(adj[frontier].any(axis=0) & (labels < 0))
            labels[reached] = next_label
            frontier = reached
        next_label += 1
    return labels


def groups_from_adjacency(ids: Sequence[str], adjacency: np.ndarray) -> tuple[Group, ...]:
    """Groups (>= 2 members) formed by the connected components of ``adjacency``."""
    return groups_from_labels(list(ids), connected_components(adjacency))
