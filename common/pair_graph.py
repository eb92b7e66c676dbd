"""Turning pairwise same-group decisions into groups: connected components of the pair graph
(scipy.sparse.csgraph), the one implementation every method and scorer uses.

Used wherever a method (or a scorer) gets pair labels rather than a partition, so that groups are a
proper clustering (docs/REFERENCES.md §1.10, §7.2) and not GROWL's order-dependent star labelling.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

from common.scene import Group, groups_from_labels


def connected_components(adjacency: np.ndarray) -> np.ndarray:
    """Component label per node of an undirected graph.

    Args:
        adjacency: (n, n) bool or 0/1 array; an edge in either direction links the pair.

    Returns:
        (n,) int64 labels 0..k-1, numbered in order of each component's smallest node index.
    """
    adj = np.asarray(adjacency).astype(bool)
    n = adj.shape[0] if adj.ndim else 0
    if adj.shape != (n, n):
        raise ValueError(f"adjacency must be square, got shape {adj.shape}")
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    # scipy labels components in the order it first reaches them, scanning nodes 0, 1, ...
    _, labels = csgraph.connected_components(sparse.csr_array(adj), directed=False)
    return labels.astype(np.int64)


def groups_from_adjacency(ids: Sequence[str], adjacency: np.ndarray) -> tuple[Group, ...]:
    """Groups (>= 2 members) formed by the connected components of ``adjacency``."""
    return groups_from_labels(list(ids), connected_components(adjacency))
