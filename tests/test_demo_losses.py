"""The demo-loss benchmark's pure parts: the whole-track orientation vote and the flip-persistence count."""

import math

import pytest

from benchmarks.bench_demo_losses import flip_persistence, vote_thetas


def test_vote_turns_the_minority_that_points_the_other_way():
    thetas = [0.1, 0.05, math.pi - 0.05, 0.0]
    out = vote_thetas(thetas, [1.0] * 4)
    assert out[0] == 0.1 and out[1] == 0.05 and out[3] == 0.0
    assert out[2] == pytest.approx(-0.05)


def test_vote_follows_the_weights_not_the_count():
    thetas = [0.0, math.pi, math.pi]
    assert vote_thetas(thetas, [10.0, 1.0, 1.0]) == pytest.approx([0.0, 0.0, 0.0])
    assert [math.cos(t) for t in vote_thetas(thetas, [1.0, 10.0, 10.0])] == pytest.approx([-1.0, -1.0, -1.0])


def test_vote_leaves_a_balanced_sequence_alone():
    assert vote_thetas([0.0, math.pi], [1.0, 1.0]) == [0.0, math.pi]


def test_flip_persistence_classes():
    got = flip_persistence([
        [True, True, True, False, False],   # majority: a vote would turn the two right ones instead
        [False, True, False, False, False],  # isolated
        [True, True, False, False, False],   # minority
        [True, False],                       # half
        [True],                              # single
        [False, False, False],
    ])
    assert got == {"frames": 21, "flipped": 8, "single": 1, "isolated": 1, "minority": 2, "half": 1, "majority": 3}
