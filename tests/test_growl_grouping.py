"""Links -> groups: components chain through a bridge person, average linkage does not."""

import numpy as np
import pytest

from common.pair_graph import connected_components
from services.grouper.growl.grouping import average_linkage, group_labels


def _bridge() -> np.ndarray:
    # two triads {0,1,2} and {4,5,6}; person 3 stands between them, linked to 2 and to 4
    p = np.full((7, 7), 0.05)
    for group in ([0, 1, 2], [4, 5, 6]):
        for i in group:
            for j in group:
                p[i, j] = 0.95
    p[3, 2] = p[2, 3] = 0.9
    p[3, 4] = p[4, 3] = 0.9
    np.fill_diagonal(p, 0.0)
    return p


def _partition(labels):
    groups = {}
    for i, lab in enumerate(labels):
        groups.setdefault(int(lab), []).append(i)
    return sorted(sorted(g) for g in groups.values())


def test_components_chain_two_groups_through_a_bridge():
    assert _partition(group_labels(_bridge(), 0.5, "components")) == [[0, 1, 2, 3, 4, 5, 6]]


def test_average_linkage_does_not_chain_through_a_bridge():
    parts = _partition(average_linkage(_bridge(), 0.5))
    assert [0, 1, 2] in [sorted(set(g) - {3}) for g in parts]
    assert not any({0, 4} <= set(g) for g in parts)
    assert len(parts) in (2, 3)


def test_average_linkage_keeps_components_apart_and_isolates_singletons():
    p = np.zeros((5, 5))
    p[0, 1] = p[1, 0] = 0.9
    p[2, 3] = p[3, 2] = 0.6
    assert _partition(average_linkage(p, 0.5)) == [[0, 1], [2, 3], [4]]
    assert _partition(average_linkage(p, 0.7)) == [[0, 1], [2], [3], [4]]


def test_connected_components_labels():
    adj = np.zeros((4, 4), bool)
    adj[0, 2] = adj[2, 0] = True
    assert connected_components(adj).tolist() == [0, 1, 0, 2]


def test_unknown_grouping_is_named():
    with pytest.raises(ValueError, match="unknown grouping 'nope'"):
        group_labels(np.zeros((2, 2)), 0.5, "nope")


def _reference_components(adjacent: np.ndarray) -> list[list[int]]:
    seen, parts = set(), []
    for s in range(len(adjacent)):
        if s in seen:
            continue
        stack, part = [s], []
        seen.add(s)
        while stack:
            i = stack.pop()
            part.append(i)
            for j in np.flatnonzero(adjacent[i]).tolist():
                if j not in seen:
                    seen.add(j)
                    stack.append(j)
        parts.append(sorted(part))
    return sorted(parts)


def test_connected_components_match_a_graph_search_on_random_graphs():
    rng = np.random.default_rng(3)
    for _ in range(50):
        n = int(rng.integers(1, 40))
        adj = rng.random((n, n)) < rng.uniform(0.01, 0.2)
        adj = np.triu(adj, 1)
        adj = adj | adj.T
        labels = connected_components(adj)
        assert _partition(labels) == _reference_components(adj)
        firsts = [int(np.flatnonzero(labels == k)[0]) for k in range(labels.max() + 1)]
        assert firsts == sorted(firsts)  # labels numbered in order of each component's first node


def _naive_average_linkage(prob: np.ndarray, threshold: float) -> list[list[int]]:
    """The definition, slowly: merge the two clusters of highest mean pair probability while > threshold."""
    clusters = [[i] for i in range(len(prob))]
    while len(clusters) > 1:
        best, pair = -1.0, None
        for a in range(len(clusters)):
            for b in range(a + 1, len(clusters)):
                mean = float(np.mean(prob[np.ix_(clusters[a], clusters[b])]))
                if mean > best:
                    best, pair = mean, (a, b)
        if best <= threshold or pair is None:
            break
        a, b = pair
        clusters[a] = sorted(clusters[a] + clusters[b])
        del clusters[b]
    return sorted(clusters)


def test_average_linkage_merges_as_its_definition_on_random_matrices():
    rng = np.random.default_rng(4)
    for _ in range(150):
        m = int(rng.integers(1, 12))
        p = rng.uniform(0, 1, (m, m)) ** 2
        p = 0.5 * (p + p.T)
        np.fill_diagonal(p, 0.0)
        for t in (0.2, 0.4, 0.6):
            assert _partition(average_linkage(p, t)) == _naive_average_linkage(p, t)


def test_average_linkage_merges_only_strictly_above_the_threshold():
    p = np.array([[0.0, 0.5], [0.5, 0.0]])
    assert _partition(average_linkage(p, 0.5)) == [[0], [1]]
    assert _partition(average_linkage(p, 0.5 - 1e-9)) == [[0, 1]]


def test_average_linkage_labels_are_first_members():
    p = np.zeros((6, 6))
    for i, j in ((1, 4), (2, 3), (3, 5), (2, 5)):
        p[i, j] = p[j, i] = 0.9
    assert average_linkage(p, 0.5).tolist() == [0, 1, 2, 2, 1, 2]
