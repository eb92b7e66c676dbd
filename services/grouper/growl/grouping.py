"""From pair probabilities to groups.

- ``components``: the paper's rule: drop pairs predicted 0 (p <= threshold), groups are the connected
  components of what is left. One confident link to a bridge person merges two groups.
- ``average``: agglomerative clustering with average linkage: repeatedly merge the two clusters with
  the highest *mean* pair probability while it exceeds the threshold. A bridge person who links
  strongly to one member of each of two groups cannot chain them, because the two groups' other
  members are unlinked and pull the average down.

Average linkage only ever merges clusters whose mean probability is above the threshold, so it never
joins two connected components of the thresholded graph; it runs inside each component, which keeps
large crowds cheap.
"""

from __future__ import annotations

import numpy as np

GROUPINGS = ("components", "average")


def connected_components(adjacent: np.ndarray) -> np.ndarray:
    """Component label per node of a symmetric bool ``(n, n)`` adjacency, labels 0..k-1 in order."""
    n = len(adjacent)
    labels = np.full(n, -1, dtype=np.int64)
    current = 0
    for start in range(n):
        if labels[start] >= 0:
            continue
        stack = [start]
        labels[start] = current
        while stack:
            i = stack.pop()
            for j in np.flatnonzero(adjacent[i] & (labels < 0)):
                labels[j] = current
                stack.append(j)
        current += 1
    return labels


def average_linkage(prob: np.ndarray, threshold: float) -> np.ndarray:
    """Cluster label per node: average-linkage agglomeration on ``prob`` (symmetric ``(n, n)``),
    merging while the best mean pair probability is > ``threshold``."""
    n = len(prob)
    labels = np.arange(n, dtype=np.int64)
    if n < 2:
        return labels
    comp = connected_components(prob > threshold)
    for c in np.unique(comp):
        idx = np.flatnonzero(comp == c)
        if len(idx) < 2:
            continue
        sub = _agglomerate(prob[np.ix_(idx, idx)], threshold)
        labels[idx] = idx[sub]
    return labels


def _agglomerate(prob: np.ndarray, threshold: float) -> np.ndarray:
    """Average linkage on one component; returns, per node, the index of its cluster's first node."""
    m = len(prob)
    sums = prob.astype(np.float64).copy()  # sum of pair probabilities between clusters
    np.fill_diagonal(sums, 0.0)
    sizes = np.ones(m)
    alive = np.ones(m, dtype=bool)
    owner = np.arange(m)
    while True:
        avg = sums / np.outer(sizes, sizes)
        avg[~alive, :] = -1.0
        avg[:, ~alive] = -1.0
        np.fill_diagonal(avg, -1.0)
        flat = int(np.argmax(avg))
        a, b = divmod(flat, m)
        if avg[a, b] <= threshold:
            break
        a, b = min(a, b), max(a, b)
        sums[a, :] += sums[b, :]
        sums[:, a] += sums[:, b]
        sums[a, a] = 0.0
        sizes[a] += sizes[b]
        alive[b] = False
        owner[owner == b] = a
    return owner


def group_labels(prob: np.ndarray, threshold: float, method: str) -> np.ndarray:
    """Group label per person from pair probabilities (``(n, n)``, symmetric)."""
    if method == "components":
        return connected_components(prob > threshold)
    if method == "average":
        return average_linkage(prob, threshold)
    raise ValueError(f"unknown grouping '{method}' (known: {', '.join(GROUPINGS)})")
