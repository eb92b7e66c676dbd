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

import math

import numpy as np

GROUPINGS = ("components", "average")


# Components up to this size are clustered by a plain-Python loop: for the 3-6 people of a typical
# group, a few list operations beat a few dozen small numpy calls per merge.
SMALL_COMPONENT = 10


def connected_components(adjacent: np.ndarray) -> np.ndarray:
    """Component label per node of a symmetric bool ``(n, n)`` adjacency (its upper triangle is
    read), labels 0..k-1 in order of each component's first node.

    Min-label propagation over the edge list with pointer jumping: every node ends with the
    smallest node index of its component, in a few vectorised passes (no per-edge Python loop).
    """
    n = len(adjacent)
    ii, jj = np.nonzero(np.triu(adjacent, 1))
    lab = np.arange(n, dtype=np.int64)
    while len(ii):
        low = np.minimum(lab[ii], lab[jj])
        new = lab.copy()
        np.minimum.at(new, ii, low)
        np.minimum.at(new, jj, low)
        new = new[new]  # jump: a node's label's label is in the same component and no larger
        if np.array_equal(new, lab):
            break
        lab = new
    _, labels = np.unique(lab, return_inverse=True)  # component minima in increasing order
    return labels.astype(np.int64)


def average_linkage(prob: np.ndarray, threshold: float) -> np.ndarray:
    """Cluster label per node: average-linkage agglomeration on ``prob`` (symmetric ``(n, n)``),
    merging while the best mean pair probability is > ``threshold``. A cluster's label is the index
    of its first node."""
    n = len(prob)
    labels = np.arange(n, dtype=np.int64)
    if n < 2:
        return labels
    comp = connected_components(prob > threshold)
    sizes = np.bincount(comp)
    first = np.full(len(sizes), n, dtype=np.int64)
    np.minimum.at(first, comp, labels)
    pair = sizes[comp] == 2  # two people joined by a link above the threshold: always one cluster
    labels[pair] = first[comp[pair]]
    order = np.argsort(comp, kind="stable")  # each component's nodes, contiguous and in index order
    ends = np.cumsum(sizes)
    for c in np.flatnonzero(sizes >= 3).tolist():
        idx = order[ends[c] - sizes[c] : ends[c]]
        sub = prob[idx[:, None], idx]
        local = _agglomerate_small(sub.tolist(), threshold) if len(idx) <= SMALL_COMPONENT else _agglomerate(sub, threshold)
        labels[idx] = idx[local]
    return labels


def _agglomerate_small(prob: list[list[float]], threshold: float) -> list[int]:
    """``_agglomerate`` on a small component, in plain Python: the same merges, the same float
    arithmetic (sums of probabilities divided by size products), rescanning every live pair."""
    m = len(prob)
    sums = [row[:] for row in prob]
    for k in range(m):
        sums[k][k] = 0.0
    sizes = [1.0] * m
    owner = list(range(m))
    alive = list(range(m))
    while len(alive) > 1:
        best, a, b = -math.inf, -1, -1
        for x in alive:  # first row with the highest mean, then its first column (as numpy argmax)
            sx, rx = sizes[x], sums[x]
            for y in alive:
                if y != x:
                    v = rx[y] / (sx * sizes[y])
                    if v > best:
                        best, a, b = v, x, y
        if best <= threshold:
            break
        a, b = min(a, b), max(a, b)
        ra, rb = sums[a], sums[b]
        for z in range(m):
            ra[z] += rb[z]
            sums[z][a] = ra[z]
        ra[a] = 0.0
        sizes[a] += sizes[b]
        owner = [a if o == b else o for o in owner]
        alive.remove(b)
    return owner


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
