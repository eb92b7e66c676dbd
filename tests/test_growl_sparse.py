"""Sparse GROWL inference (candidate pairs within the cut-off, edge-list messages) agrees with the
dense pass: same pair features, same logits on listed pairs, same groups."""

import math

import numpy as np
import pytest
import torch

from benchmarks.random_layouts import random_scene
from common.scene_io import read_frames
from services.grouper.growl import features
from services.grouper.growl.config import BEST, CONFIGS, PAPER, get_config
from services.grouper.growl.inference import (
    PAIR_CUTOFF,
    build_net,
    directed_probabilities,
    groups_from_probabilities,
    sparse_cutoff,
)
from services.grouper.methods import make_method
from tests.conftest import dataset

torch.set_num_threads(1)


def _scene(n: int, seed: int, side: float = 12.0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(0, side, size=(n, 2)), rng.uniform(-math.pi, math.pi, size=n)


def _canonical(groups) -> list[list[str]]:
    return sorted(sorted(g) for g in groups)


def test_pair_features_at_equals_the_dense_rows_exactly():
    pos, theta = _scene(30, 1)
    dense = features.pair_features(pos, theta)
    i, j = features.candidate_pairs(pos, 4.0)
    assert len(i) > 0 and (i < j).all()
    d = np.sqrt(((pos[:, None] - pos[None]) ** 2).sum(-1))
    expected = np.argwhere(np.triu(d <= 4.0, 1))
    assert np.array_equal(np.stack([i, j], 1), expected)
    ii, jj = np.concatenate([i, j]), np.concatenate([j, i])
    assert np.array_equal(features.pair_features_at(pos, theta, ii, jj), dense[ii, jj])


def test_sparse_batch_lists_the_dense_message_graph():
    scenes = [_scene(25, 2), _scene(1, 3), _scene(0, 4), _scene(9, 5, side=3.0)]
    sparse = features.encode_sparse(scenes, "invariant", radius=3.0, cutoff=5.0)
    assert sparse.node_offsets.tolist() == [0, 25, 26, 26, 35]
    idx = sparse.pair_index.numpy()
    assert np.array_equal(idx[:, sparse.reverse.numpy()], idx[::-1])  # reverse pairs (i, j) with (j, i)
    for k, (pos, theta) in enumerate(scenes):
        dense = features.encode([(pos, theta)], "invariant", 3.0)
        n, base = len(pos), sparse.node_offsets[k]
        adj = np.zeros((n, n), np.float32)
        e = sparse.edges.numpy()
        e = e[(e >= sparse.pair_offsets[k]) & (e < sparse.pair_offsets[k + 1])]
        adj[idx[0, e] - base, idx[1, e] - base] = 1.0
        assert np.array_equal(adj, dense.adjacency[0, :n, :n].numpy())


SPARSE_CONFIGS = [name for name, cfg in CONFIGS.items() if sparse_cutoff(cfg) is not None]


def test_the_sparse_path_covers_best_and_its_variants():
    assert {"best", "best-asymmetric", "best-components", "best-single-triplets"} <= set(SPARSE_CONFIGS)


@pytest.mark.parametrize("name", SPARSE_CONFIGS)
def test_sparse_logits_equal_dense_logits_on_listed_pairs(name):
    config = get_config(name)
    torch.manual_seed(0)
    net = build_net(config).eval()
    scenes = [_scene(40, 6), _scene(7, 7), _scene(2, 8, side=1.0)]
    sparse = features.encode_sparse(scenes, config.encoding, config.radius, cutoff=4.0, triplets=config.triplet_hidden > 0)
    with torch.inference_mode():
        s = net.forward_pairs(sparse.nodes, sparse.pair_index, sparse.pairs, sparse.reverse, sparse.edges, sparse.triplets)
        idx = sparse.pair_index.numpy()
        for k, scene in enumerate(scenes):
            dense = features.encode([scene], config.encoding, config.radius)
            full = net(dense.nodes, dense.adjacency, dense.pairs)[0].numpy()
            lo, hi, base = sparse.pair_offsets[k], sparse.pair_offsets[k + 1], sparse.node_offsets[k]
            assert hi > lo
            np.testing.assert_allclose(s[lo:hi].numpy(), full[idx[0, lo:hi] - base, idx[1, lo:hi] - base], atol=1e-5)


def test_sparse_is_used_only_where_the_model_sees_distances():
    assert sparse_cutoff(BEST) == PAIR_CUTOFF >= BEST.radius
    assert sparse_cutoff(PAPER) is None  # raw room coordinates: no distance input
    assert sparse_cutoff(get_config("best-fullgraph")) is None  # messages over every pair
    assert sparse_cutoff(get_config("best-nopairs")) is None


@pytest.mark.shared_data
def test_bundled_model_sparse_and_dense_give_the_same_groups():
    est = make_method("growl")
    est.predict(random_scene(np.random.default_rng(0), 6))
    net, config, thr = est.network_, est.growl_config, est.threshold_used
    assert sparse_cutoff(config) is not None
    rng = np.random.default_rng(11)
    frames = read_frames(dataset("salsa_cpp"))[::10] + [random_scene(rng, n) for n in (50, 120, 200, 200)]
    scenes = [features.frame_arrays(f) for f in frames]
    dense = directed_probabilities(net, config, scenes, cutoff=None)
    sparse = directed_probabilities(net, config, scenes)  # the default: sparse for this configuration
    far_pairs = 0
    for f, (pos, _), a, b in zip(frames, scenes, dense, sparse):
        d = np.sqrt(((pos[:, None] - pos[None]) ** 2).sum(-1))
        near = d <= PAIR_CUTOFF - 1e-3
        np.testing.assert_allclose(b[near], a[near], atol=1e-5)
        assert (b[d > PAIR_CUTOFF + 1e-3] == 0).all()
        far_pairs += int((d > PAIR_CUTOFF + 1e-3).sum())
        for t in (0.3, thr, 0.8):
            assert _canonical(groups_from_probabilities(f.ids, b, config, t)) == _canonical(
                groups_from_probabilities(f.ids, a, config, t)
            ), (f.frame, t)
    assert far_pairs > 10_000  # the crowds do have pairs beyond the cut-off
