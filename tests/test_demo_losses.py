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
    got = flip_persistence(
        [
            [True, True, True, False, False],  # majority: a vote would turn the two right ones instead
            [False, True, False, False, False],  # isolated
            [True, True, False, False, False],  # minority
            [True, False],  # half
            [True],  # single
            [False, False, False],
        ]
    )
    assert got == {"frames": 21, "flipped": 8, "single": 1, "isolated": 1, "minority": 2, "half": 1, "majority": 3}


class _Grouper:
    """Groups p0+p1 in every frame but the one listed in ``odd`` (no group there)."""

    threshold_used = 0.5

    class growl_config:
        grouping = "components"

    def __init__(self, odd):
        self.odd, self.calls = odd, 0

    def _together(self):
        self.calls += 1
        return self.calls - 1 not in self.odd

    def predict(self, frame):
        return (("p0", "p1"),) if self._together() else ()

    def link_probabilities(self, frame):
        import numpy as np

        p = 0.9 if self._together() else 0.2
        return np.array([[0.0, p], [p, 0.0]])


def _frames(n):
    from benchmarks.bench_demo_losses import Seen, SeenFrame

    return [
        SeenFrame(i, 0, [Seen(0.0, 0.0, 0.0, (0, 0, 1, 1), 0.0, "a"), Seen(1.0, 0.0, 3.1, (2, 0, 3, 1), 0.0, "b")], (), {})
        for i in range(n)
    ]


def test_temporal_groupers_ride_out_one_odd_frame_and_plain_grouping_does_not():
    from benchmarks.bench_demo_losses import temporal_groups

    for name in ("partition-vote", "pair-ema"):
        got = temporal_groups(name, _frames(5), _Grouper(odd={3}))
        assert got == [(("p0", "p1"),)] * 5, name
    # a persistent change is followed: from frame 2 on they stand apart
    got = temporal_groups("partition-vote", _frames(8), _Grouper(odd=set(range(2, 8))))
    assert got[-1] == () and got[0] == (("p0", "p1"),)
