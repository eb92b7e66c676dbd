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
    """Component label per node of a symmetric bool ``(n, n)`` adjacency, labels 0..k-1 in order of
    each component's first node (union-find over the edge list)."""
    n = len(adjacent)
    parent = list(range(n))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    ii, jj = np.nonzero(np.triu(adjacent, 1))
    for i, j in zip(ii.tolist(), jj.tolist()):
        ri, rj = root(i), root(j)
        if ri != rj:
            parent[max(ri, rj)] = min(ri, rj)
    labels = np.empty(n, dtype=np.int64)
    seen: dict[int, int] = {}
    for i in range(n):
        labels[i] = seen.setdefault(root(i), len(seen))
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
    """Average linkage on one component; returns, per node, the index of its cluster's first node.

    Keeps the mean-probability matrix between live clusters and, per row, its best partner, so a
    merge costs O(m) plus re-scanning the few rows whose best partner was one of the merged clusters.
    """
    m = len(prob)
    sums = prob.astype(np.float64).copy()  # sum of pair probabilities between clusters
    np.fill_diagonal(sums, 0.0)
    sizes = np.ones(m)
    avg = sums.copy()
    np.fill_diagonal(avg, -np.inf)
    best = avg.argmax(axis=1)
    best_val = avg[np.arange(m), best]
    owner = np.arange(m)
    while True:
        a = int(best_val.argmax())
        if best_val[a] <= threshold:
            break
        b = int(best[a])
        a, b = min(a, b), max(a, b)
        sums[a, :] += sums[b, :]
        sums[:, a] = sums[a, :]
        sums[a, a] = 0.0
        sizes[a] += sizes[b]
        owner[owner == b] = a
        # b is gone
        avg[b, :] = -np.inf
        avg[:, b] = -np.inf
        best_val[b] = -np.inf
        # a's new means
        row = sums[a, :] / (sizes[a] * sizes)
        alive = np.isfinite(avg[:, a]) | np.isfinite(avg[a, :])
        row[~alive] = -np.inf
        row[a] = -np.inf
        avg[a, :] = row
        avg[:, a] = row
        best[a] = int(row.argmax())
        best_val[a] = row[best[a]]
        # other rows: re-scan those whose best partner was merged, else compare with the new column
        stale = np.flatnonzero(((best == a) | (best == b)) & np.isfinite(best_val))
        stale = stale[stale != a]
        for i in stale:
            best[i] = int(avg[i].argmax())
            best_val[i] = avg[i, best[i]]
        better = np.isfinite(best_val) & (row > best_val)
        better[a] = False
        best[better] = a
        best_val[better] = row[better]
    return owner


def group_labels(prob: np.ndarray, threshold: float, method: str) -> np.ndarray:
    """Group label per person from pair probabilities (``(n, n)``, symmetric)."""
    if method == "components":
        return connected_components(prob > threshold)
    if method == "average":
        return average_linkage(prob, threshold)
    raise ValueError(f"unknown grouping '{method}' (known: {', '.join(GROUPINGS)})")
