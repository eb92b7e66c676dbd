"""From pair probabilities to groups.

- ``components``: the paper's rule: drop pairs predicted 0 (p <= threshold), groups are the connected
  components of what is left. One confident link to a bridge person merges two groups.
- ``average``: agglomerative clustering with average linkage: repeatedly merge the two clusters with
  the highest *mean* pair probability while it exceeds the threshold. A bridge person who links
  strongly to one member of each of two groups cannot chain them, because the two groups' other
  members are unlinked and pull the average down.

Both come from scipy: ``common.pair_graph.connected_components`` (scipy.sparse.csgraph) and
``scipy.cluster.hierarchy``'s average linkage (UPGMA) on the distance 1 - p, cut below
1 - threshold. Average linkage never inverts (a merge is never closer than the one before it), so
cutting the finished tree equals stopping the merges at the threshold.
"""

from __future__ import annotations

import numpy as np
from scipy.cluster.hierarchy import fcluster, linkage
from scipy.spatial.distance import squareform

from common.pair_graph import connected_components

GROUPINGS = ("components", "average")


def average_linkage(prob: np.ndarray, threshold: float) -> np.ndarray:
    """Cluster label per node: average-linkage agglomeration on ``prob`` (symmetric ``(n, n)``),
    merging while the best mean pair probability is > ``threshold``. A cluster's label is the index
    of its first node."""
    n = len(prob)
    labels = np.arange(n, dtype=np.int64)
    if n < 2:
        return labels
    distance = 1.0 - np.asarray(prob, dtype=np.float64)
    np.fill_diagonal(distance, 0.0)
    tree = linkage(squareform(distance, checks=False), method="average")
    # merge iff mean probability > threshold, i.e. mean distance < 1 - threshold (strictly; in
    # distances, a mean within one rounding step, ~1e-16, of the threshold counts as on it)
    flat = fcluster(tree, t=np.nextafter(1.0 - threshold, -np.inf), criterion="distance")
    first = np.full(int(flat.max()) + 1, n, dtype=np.int64)
    np.minimum.at(first, flat, labels)
    return first[flat]


def group_labels(prob: np.ndarray, threshold: float, method: str) -> np.ndarray:
    """Group label per person from pair probabilities (``(n, n)``, symmetric)."""
    if method == "components":
        return connected_components(prob > threshold)
    if method == "average":
        return average_linkage(prob, threshold)
    raise ValueError(f"unknown grouping '{method}' (known: {', '.join(GROUPINGS)})")
