"""The paired block bootstrap of a Setti F1 difference (common.paired_bootstrap): worked examples."""

import numpy as np
import pytest

from common.paired_bootstrap import (
    PairedRun,
    block_counts,
    f1_of_means,
    frame_precision_recall,
    paired_difference,
)


def test_frame_precision_recall_is_setti_per_frame():
    truths = [[("a", "b")], [("a", "b"), ("c", "d")]]
    predicted = [[("a", "b")], [("a", "b")]]
    assert frame_precision_recall(truths, predicted, 2 / 3).tolist() == [[1.0, 1.0], [1.0, 0.5]]
    with pytest.raises(ValueError, match="2 ground-truth frames but 1 predicted"):
        frame_precision_recall(truths, predicted[:1], 2 / 3)


def test_f1_is_that_of_the_mean_precision_and_recall():
    pr = np.array([[1.0, 1.0], [1.0, 0.5], [0.0, 0.0]])
    p, r = 2 / 3, 0.5
    assert float(f1_of_means(pr)) == pytest.approx(2 * p * r / (p + r))
    # two resamples: the second frame twice and the third not at all; only the first frame
    p, r = 1.0, 2 / 3
    both = f1_of_means(pr, np.array([[1, 2, 0], [1, 0, 0]]))
    assert both.tolist() == pytest.approx([2 * p * r / (p + r), 1.0])
    assert float(f1_of_means(np.zeros((2, 2)))) == 0.0


def test_blocks_stay_inside_their_stream():
    counts = block_counts([5, 3], block_frames=2, resamples=500, rng=np.random.default_rng(1))
    assert counts.shape == (500, 8)
    # blocks: frames 0-1, 2-3, 4 | 5-6, 7; frames of one block are always drawn together
    for a, b in ((0, 1), (2, 3), (5, 6)):
        assert (counts[:, a] == counts[:, b]).all()
    assert not (counts[:, 4] == counts[:, 5]).all()  # the last block of a stream ends with it
    assert (counts[:, [0, 2, 4, 5, 7]].sum(axis=1) == 5).all()  # as many blocks drawn as there are
    with pytest.raises(ValueError, match="block_frames"):
        block_counts([5], 0, 10, np.random.default_rng(0))


def test_the_same_predictions_differ_by_nothing():
    pr = np.random.default_rng(0).uniform(size=(40, 2))
    d = paired_difference([PairedRun(pr, pr.copy(), (25, 15))])
    assert (d.difference, d.low, d.high) == (0.0, 0.0, 0.0)


def test_a_gain_on_every_block_has_an_interval_above_zero_and_a_coin_flip_has_one_around_it():
    rng = np.random.default_rng(3)
    a = rng.uniform(0.5, 0.9, size=(60, 2))
    better = PairedRun(a, np.minimum(a + 0.05, 1.0), (60,))
    d = paired_difference([better], block_frames=5)
    assert d.low > 0 and d.high > d.difference > d.low
    # b gains 0.2 on half of the blocks and loses 0.2 on the other half: the interval holds zero
    sign = np.repeat(np.tile([1.0, -1.0], 6), 5)[:, None]
    noisy = PairedRun(np.full((60, 2), 0.6), 0.6 + 0.2 * sign * np.ones((60, 2)), (60,))
    d = paired_difference([noisy], block_frames=5)
    assert d.low < 0 < d.high and d.difference == pytest.approx(0.0)


def test_several_runs_average_their_differences_and_the_draws_repeat_with_the_seed():
    a = np.full((10, 2), 0.5)
    runs = [PairedRun(a, a + 0.1, (10,)), PairedRun(a, a - 0.3, (4, 6))]
    d = paired_difference(runs, seed=7)
    assert d.difference == pytest.approx((0.1 - 0.3) / 2)
    assert paired_difference(runs, seed=7) == d
    assert d.as_dict()["resamples"] == 2000.0


def test_bad_runs_are_named():
    with pytest.raises(ValueError, match=r"must both be \(5, 2\) for streams of \[5\]"):
        PairedRun(np.zeros((5, 2)), np.zeros((4, 2)), (5,))
    with pytest.raises(ValueError, match="no runs"):
        paired_difference([])
    with pytest.raises(ValueError, match="level"):
        paired_difference([PairedRun(np.zeros((1, 2)), np.zeros((1, 2)), (1,))], level=1.0)
