"""GROWL network: shapes, permutation equivariance, symmetric pair scores, invariance of ``best``."""

import math

import numpy as np
import pytest
import torch

from services.grouper.growl import features
from services.grouper.growl.config import BEST, PAPER
from services.grouper.growl.inference import build_net, directed_probabilities
from services.grouper.growl.model import GROWLNet, SAGEMean

torch.set_num_threads(1)


def _scene(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(0, 6, size=(n, 2)), rng.uniform(-math.pi, math.pi, size=n)


def test_batch_shapes_and_padding_mask():
    scenes = [_scene(5, 1), _scene(3, 2)]
    batch = features.encode(scenes, "invariant", labels=[np.eye(5, dtype=bool), np.eye(3, dtype=bool)])
    assert batch.nodes.shape == (2, 5, 1)
    assert batch.pairs.shape == (2, 5, 5, features.PAIR_DIM)
    assert batch.mask.tolist() == [[True] * 5, [True] * 3 + [False] * 2]
    assert batch.adjacency[1, :3, :3].sum() == 6 and batch.adjacency[1, 3:].sum() == 0
    assert batch.pair_mask[1].sum() == 6 and not batch.pair_mask[0].diagonal().any()
    net = build_net(BEST)
    logits = net(batch.nodes, batch.adjacency, batch.pairs)
    assert logits.shape == (2, 5, 5)
    h = net.embed(batch.nodes, batch.adjacency, batch.pairs)
    assert h.shape == (2, 5, BEST.hidden * BEST.members)  # best merges its members side by side


def test_padding_does_not_change_real_people():
    small = _scene(4, 3)
    alone = features.encode([small], "invariant")
    padded = features.encode([small, _scene(9, 4)], "invariant")
    net = build_net(BEST).eval()
    a = net(alone.nodes, alone.adjacency, alone.pairs)[0]
    b = net(padded.nodes, padded.adjacency, padded.pairs)[0, :4, :4]
    assert torch.allclose(a, b, atol=1e-5)


@pytest.mark.parametrize("config", [PAPER, BEST], ids=["paper", "best"])
def test_embeddings_are_permutation_equivariant(config):
    torch.manual_seed(0)
    pos, theta = _scene(7, 5)
    perm = np.random.default_rng(1).permutation(7)
    net = build_net(config).eval()
    b1 = features.encode([(pos, theta)], config.encoding)
    b2 = features.encode([(pos[perm], theta[perm])], config.encoding)
    h1 = net.embed(b1.nodes, b1.adjacency, b1.pairs)[0]
    h2 = net.embed(b2.nodes, b2.adjacency, b2.pairs)[0]
    assert torch.allclose(h1[perm], h2, atol=1e-5)
    s1 = net(b1.nodes, b1.adjacency, b1.pairs)[0]
    s2 = net(b2.nodes, b2.adjacency, b2.pairs)[0]
    assert torch.allclose(s1[perm][:, perm], s2, atol=1e-5)


def test_best_decoder_is_symmetric_and_paper_decoder_is_not():
    torch.manual_seed(0)
    scene = [_scene(6, 6)]
    best = directed_probabilities(build_net(BEST), BEST, scene)[0]
    assert np.allclose(best, best.T, atol=1e-6)
    paper = directed_probabilities(build_net(PAPER), PAPER, scene)[0]
    assert not np.allclose(paper, paper.T, atol=1e-4)  # the paper's decoder scores (i, j) != (j, i)


def test_best_is_invariant_to_rotating_and_translating_the_scene():
    torch.manual_seed(0)
    pos, theta = _scene(9, 7)
    a = 1.234
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    moved = (pos @ rot.T + np.array([-40.0, 17.5]), theta + a)
    net = build_net(BEST)
    p1 = directed_probabilities(net, BEST, [(pos, theta)])[0]
    p2 = directed_probabilities(net, BEST, [moved])[0]
    assert np.allclose(p1, p2, atol=1e-4)
    # the paper's raw (x, y, theta) input is not invariant: the same move changes its scores
    paper = build_net(PAPER)
    q1 = directed_probabilities(paper, PAPER, [(pos, theta)])[0]
    q2 = directed_probabilities(paper, PAPER, [moved])[0]
    assert not np.allclose(q1, q2, atol=1e-3)


def test_sage_mean_matches_its_formula():
    torch.manual_seed(0)
    layer = SAGEMean(3, 4)
    h = torch.randn(1, 4, 3)
    adj = torch.tensor([[[0, 1, 1, 0], [1, 0, 0, 0], [1, 0, 0, 0], [0, 0, 0, 0]]], dtype=torch.float32)
    out = layer(h, adj)
    expect0 = layer.self_linear(h[0, 0]) + layer.neigh_linear((h[0, 1] + h[0, 2]) / 2)
    expect3 = layer.self_linear(h[0, 3])  # no neighbours: neighbour term 0
    assert torch.allclose(out[0, 0], expect0, atol=1e-6)
    assert torch.allclose(out[0, 3], expect3, atol=1e-6)


def test_radius_graph_limits_neighbours():
    pos = np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 0.0]])
    batch = features.encode([(pos, np.zeros(3))], "invariant", radius=2.0)
    assert batch.adjacency[0].tolist() == [[0, 1, 0], [1, 0, 0], [0, 0, 0]]


def test_pair_features_geometry():
    # i at origin facing +x, j 2 m ahead facing back at i: bearings 0 and effort 0
    pf = features.pair_features(np.array([[0.0, 0.0], [2.0, 0.0]]), np.array([0.0, math.pi]))
    d, cb, _sb, cb2, _sb2, crel, _srel, effort = pf[0, 1, :8]
    assert d == pytest.approx(2.0) and cb == pytest.approx(1.0) and cb2 == pytest.approx(1.0)
    assert crel == pytest.approx(-1.0) and effort == pytest.approx(0.0, abs=1e-6)
    assert pf[0, 1, 8] == pytest.approx(1.0)  # focal points 0.5 m ahead of each: 1 m apart


def test_growlnet_requires_pairs_for_edge_messages():
    net = GROWLNet(1, 8, features.PAIR_DIM, edge_messages=True)
    with pytest.raises(ValueError, match="pair features"):
        net(torch.ones(1, 3, 1), torch.ones(1, 3, 3), None)


def test_triplet_context_reads_only_third_people_near_both_ends():
    torch.manual_seed(0)
    from services.grouper.growl.model import TripletContext

    ctx = TripletContext(features.PAIR_DIM, 4)
    with torch.no_grad():
        for p in ctx.parameters():
            p.normal_(0.0, 0.5)
    # people 0 and 1 stand 1 m apart; 2 is near both, 3 is 20 m away (outside the 3 m graph of both)
    pos = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.8], [20.0, 0.0]])
    theta = np.array([0.0, math.pi, -1.0, 0.3])

    def context(p, t):
        b = features.encode([(p, t)], "invariant", radius=3.0)
        with torch.no_grad():
            return ctx(b.pairs, b.adjacency)[0]

    base = context(pos, theta)
    assert base.shape == (4, 4, 8)
    far_moved = pos.copy()
    far_moved[3] = [25.0, 3.0]
    # 3 is in nobody's graph: moving and turning it changes no context among the others
    torch.testing.assert_close(context(far_moved, theta + np.array([0, 0, 0, 2.0]))[:3, :3], base[:3, :3])
    near_moved = pos.copy()
    near_moved[2] = [0.5, -0.8]
    assert float((context(near_moved, theta)[0, 1] - base[0, 1]).abs().max()) > 1e-3  # 2 is heard by the pair
    # someone near 0 but beyond the radius of 1 is not a third person of the pair (0, 1)
    with_one_sided = np.vstack([pos, [[-2.5, 0.0]]]), np.append(theta, 0.5)
    moved_one_sided = np.vstack([pos, [[-2.0, 1.5]]]), np.append(theta, -2.0)
    torch.testing.assert_close(context(*with_one_sided)[0, 1], context(*moved_one_sided)[0, 1])
    torch.testing.assert_close(context(*with_one_sided)[0, 1], base[0, 1])
    # with only two people there is no third: the pair's context is zero
    pair = context(pos[:2], theta[:2])
    assert float(pair[0, 1].abs().max()) == 0.0 and float(pair[1, 0].abs().max()) == 0.0


def test_triplet_configuration_is_symmetric_invariant_and_sparse_equals_dense():
    from dataclasses import replace

    config = replace(BEST, triplet_hidden=6)
    torch.manual_seed(1)
    net = build_net(config)
    with torch.no_grad():
        for p in net.parameters():
            p.normal_(0.0, 0.3)
    pos, theta = _scene(8, 3)
    p1 = directed_probabilities(net, config, [(pos, theta)])[0]
    # a spread-out crowd: pairs beyond the 6 m cut-off, third people beyond it from one end
    crowd = (np.random.default_rng(5).uniform(0, 14, size=(40, 2)), np.random.default_rng(6).uniform(-3, 3, size=40))
    scenes = [(pos, theta), crowd, (pos[:2], theta[:2])]
    dense = directed_probabilities(net, config, scenes, cutoff=None)
    sparse = directed_probabilities(net, config, scenes, cutoff=6.0)
    for d, s, (q, _) in zip(dense, sparse, scenes):
        dist = np.linalg.norm(q[:, None] - q[None], axis=-1)
        within = dist <= 6.0
        assert np.allclose(d[within], s[within], atol=1e-5) and np.all(s[~within] == 0.0)
    assert float(np.abs(dense[1]).max()) > 0.01
    assert np.allclose(p1, p1.T, atol=1e-6)
    a = 0.7
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    p2 = directed_probabilities(net, config, [(pos @ rot.T + 3.0, theta + a)])[0]
    assert np.allclose(p1, p2, atol=1e-4)
