"""GROWL seed ensembles: the merged wide network is exactly the mean of its members' logits."""

import math
from dataclasses import replace

import numpy as np
import pytest
import torch

from common.scene_io import read_frames
from services.grouper.growl import checkpoint, features
from services.grouper.growl.config import BEST_SINGLE, PAPER
from services.grouper.growl.ensemble import merge_members
from services.grouper.growl.inference import build_net
from services.grouper.growl.training import train
from tests.conftest import dataset

torch.set_num_threads(1)


def _scene(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(0, 5, size=(n, 2)), rng.uniform(-math.pi, math.pi, size=n)


def _randomised(config, seed: int):
    """A network with random biases too (fresh layers start with small ones), so every block is checked."""
    torch.manual_seed(seed)
    net = build_net(config)
    with torch.no_grad():
        for p in net.parameters():
            p.normal_(0.0, 0.5)
    return net.eval()


@pytest.mark.parametrize(
    "config",
    [BEST_SINGLE, PAPER, replace(BEST_SINGLE, symmetric=False, decoder_pairs=False), replace(BEST_SINGLE, triplet_hidden=5)],
    ids=["best", "paper", "best-plain-decoder", "best-triplets"],
)
def test_merged_logits_are_the_mean_of_member_logits(config):
    members = [_randomised(config, seed) for seed in range(3)]
    merged = merge_members(members, build_net(replace(config, members=3)))
    assert merged.decoder.out.in_features == 3 * config.hidden
    batch = features.encode([_scene(9, 1), _scene(4, 2)], config.encoding, config.radius)
    with torch.inference_mode():
        expected = torch.stack([m(batch.nodes, batch.adjacency, batch.pairs) for m in members]).mean(0)
        got = merged(batch.nodes, batch.adjacency, batch.pairs)
        # the members disagree, so a wrong block would show
        assert float((expected - members[0](batch.nodes, batch.adjacency, batch.pairs)).abs().max()) > 0.1
    torch.testing.assert_close(got, expected, atol=1e-4, rtol=1e-4)


def test_merged_sparse_pass_equals_the_mean_of_member_logits():
    members = [_randomised(BEST_SINGLE, seed) for seed in (4, 5)]
    merged = merge_members(members, build_net(replace(BEST_SINGLE, members=2)))
    sparse = features.encode_sparse([_scene(30, 3)], BEST_SINGLE.encoding, BEST_SINGLE.radius, cutoff=6.0)
    args = (sparse.nodes, sparse.pair_index, sparse.pairs, sparse.reverse, sparse.edges)
    with torch.inference_mode():
        expected = torch.stack([m.forward_pairs(*args) for m in members]).mean(0)
        torch.testing.assert_close(merged.forward_pairs(*args), expected, atol=1e-4, rtol=1e-4)


@pytest.mark.shared_data
def test_training_members_merges_the_networks_of_consecutive_seeds(tmp_path):
    frames = read_frames(dataset("coffeebreak"))
    fit, val = frames[:30], frames[90:110]
    config = replace(BEST_SINGLE, members=2)
    result = train(config, fit, val, seed=1, epochs=2)
    # seed 1 of a 2-member ensemble = members trained with seeds 2 and 3, each on its own
    singles = [train(BEST_SINGLE, fit, val, seed=s, epochs=2).net for s in (2, 3)]
    batch = features.encode([features.frame_arrays(f) for f in val[:3]], BEST_SINGLE.encoding, BEST_SINGLE.radius)
    with torch.inference_mode():
        expected = torch.stack([s(batch.nodes, batch.adjacency, batch.pairs) for s in singles]).mean(0)
        torch.testing.assert_close(result.net(batch.nodes, batch.adjacency, batch.pairs), expected, atol=1e-4, rtol=1e-4)
    assert result.validation and 0.05 <= result.threshold <= 0.95
    assert {row["member"] for row in result.history} == {0, 1}
    assert [m["seed"] for m in result.members] == [2, 3] and result.epoch == max(m["epoch"] for m in result.members)
    # the model file records members, so loading rebuilds the wide network
    path = tmp_path / "ens.pt"
    checkpoint.save(path, result.net, config, result.threshold)
    loaded = checkpoint.load(path)
    assert loaded.config.members == 2
    with torch.inference_mode():
        torch.testing.assert_close(loaded.net(batch.nodes, batch.adjacency, batch.pairs), expected, atol=1e-4, rtol=1e-4)


@pytest.mark.shared_data
def test_members_must_be_positive():
    with pytest.raises(ValueError, match="members=0"):
        build_net(replace(BEST_SINGLE, members=0))
    frames = read_frames(dataset("coffeebreak"))[:4]
    with pytest.raises(ValueError, match="members=0"):
        train(replace(BEST_SINGLE, members=0), frames)
