"""Both group metrics: Setti's (canonical) and the GROWL-compatible re-scorer (paper comparison only)."""

import random

import numpy as np
import pytest

from common import growl_compat_metric as compat
from common.group_metric import TWO_THIRDS, score_frame, score_frames
from common.pair_graph import connected_components, groups_from_adjacency
from common.scene_io import read_frames
from tests.conftest import dataset

# --- Setti, worked cases of docs/REFERENCES.md §2.5 --------------------------------------------


@pytest.mark.parametrize(
    ("detected", "matched"),
    [
        ([["a", "b"]], True),
        ([["a", "b", "x"]], True),  # 2 / max(2, 3) = 2/3
        ([["a", "b", "x", "y"]], False),  # 2 / 4
        ([["a", "x"]], False),
    ],
)
def test_setti_dyad(detected, matched):
    s = score_frame([["a", "b"]], detected, TWO_THIRDS)
    assert (s.tp, s.fp, s.fn) == ((1, 0, 0) if matched else (0, 1, 1))


@pytest.mark.parametrize(
    ("detected", "matched"),
    [
        ([["a", "b", "c"]], True),
        ([["a", "b"]], True),  # 2 of 3 members, detection size 2
        ([["a", "b", "x"]], True),  # 2 members in a detection of size 3
        ([["a", "b", "x", "y"]], False),  # detection of size 4: 2/4
        ([["a", "b", "c", "x"]], True),  # 3/4 >= 2/3
        ([["a", "x", "y"]], False),  # 1 member only
    ],
)
def test_setti_triad(detected, matched):
    assert score_frame([["a", "b", "c"]], detected, TWO_THIRDS).tp == int(matched)


def test_setti_threshold_one_needs_exact_groups():
    assert score_frame([["a", "b", "c"]], [["a", "b", "c"]], 1.0).tp == 1
    assert score_frame([["a", "b", "c"]], [["a", "b"]], 1.0).tp == 0
    assert score_frame([["a", "b"]], [["a", "b", "x"]], 1.0).tp == 0
    assert score_frame([["a", "b"]], [["a", "b", "x"]], TWO_THIRDS).tp == 1


def test_setti_degenerate_frames():
    both = score_frame([], [["a"]])  # singletons are removed first
    assert (both.precision, both.recall, both.degenerate) == (1.0, 1.0, "both_empty")
    no_det = score_frame([["a", "b"], ["c", "d"]], [])
    assert (no_det.precision, no_det.recall, no_det.fn, no_det.degenerate) == (1.0, 0.0, 2, "no_detection")
    no_truth = score_frame([["a"]], [["a", "b"], ["c", "d", "e"]])
    assert (no_truth.precision, no_truth.recall, no_truth.fp, no_truth.degenerate) == (0.0, 1.0, 2, "no_truth")
    agg = score_frames([[], [["a", "b"]], []], [[], [], [["a", "b"]]])
    assert agg.degenerate == {"both_empty": 1, "no_detection": 1, "no_truth": 1}
    assert agg.precision == pytest.approx(2 / 3) and agg.recall == pytest.approx(2 / 3)


def test_setti_f1_of_means_is_not_mean_of_f1():
    truths = [[["a", "b"]], [["a", "b"], ["c", "d"]]]
    dets = [[["a", "b"]], [["a", "b"], ["c", "x"], ["d", "y"], ["e", "f"]]]
    # frame 1: P = R = 1; frame 2: P = 1/4, R = 1/2
    s = score_frames(truths, dets)
    p, r = (1 + 0.25) / 2, (1 + 0.5) / 2
    assert s.precision == pytest.approx(p) and s.recall == pytest.approx(r)
    assert s.f1 == pytest.approx(2 * p * r / (p + r))  # 0.6818...
    assert s.mean_frame_f1 == pytest.approx((1 + 2 * 0.25 * 0.5 / 0.75) / 2)  # 0.6667
    assert s.f1 != pytest.approx(s.mean_frame_f1)


def _relabel(groups, mapping, rng):
    out = [[mapping[m] for m in g] for g in groups]
    for g in out:
        rng.shuffle(g)
    rng.shuffle(out)
    return out


@pytest.mark.parametrize("seed", range(5))
def test_both_metrics_are_invariant_to_relabelling(seed):
    rng = random.Random(seed)
    ids = [f"p{k}" for k in range(12)]
    frames_t, frames_d = [], []
    for _ in range(8):
        people = ids[:]
        rng.shuffle(people)
        cut = sorted(rng.sample(range(1, 12), 4))
        frames_t.append([people[a:b] for a, b in zip([0] + cut, cut + [12])])
        rng.shuffle(people)
        cut = sorted(rng.sample(range(1, 12), 3))
        frames_d.append([people[a:b] for a, b in zip([0] + cut, cut + [12])])
    perm = ids[:]
    rng.shuffle(perm)
    mapping = dict(zip(ids, perm))
    rt = [_relabel(g, mapping, rng) for g in frames_t]
    rd = [_relabel(g, mapping, rng) for g in frames_d]
    for t in (TWO_THIRDS, 1.0):
        a, b = score_frames(frames_t, frames_d, t), score_frames(rt, rd, t)
        assert (a.precision, a.recall, a.f1) == pytest.approx((b.precision, b.recall, b.f1))
    # GROWL's scorer breaks ties by cluster order, so it is invariant only to renaming ids
    renamed_t = [[[mapping[m] for m in g] for g in fr] for fr in frames_t]
    renamed_d = [[[mapping[m] for m in g] for g in fr] for fr in frames_d]
    a, b = compat.score_frames(frames_t, frames_d), compat.score_frames(renamed_t, renamed_d)
    assert (a.precision, a.recall, a.f1) == pytest.approx((b.precision, b.recall, b.f1))


# --- GROWL-compatible scorer, quirks of docs/REFERENCES.md §1.7 -------------------------------


def test_compat_ignores_prediction_size_and_reuses_clusters():
    truth = [["a", "b"], ["c", "d"]]
    s = compat.score_frame(truth, [["a", "b", "c", "d", "e", "f"]])
    assert (s.tp, s.fp, s.fn, s.f1) == (2, 0, 0, 1.0)
    assert score_frame(truth, [["a", "b", "c", "d", "e", "f"]]).tp == 0  # Setti: 2/6


def test_compat_drops_unmatched_truth_and_floors_f1():
    s = compat.score_frame([["a", "b"], ["c", "d"]], [["a", "b"]])
    assert (s.tp, s.fn, s.skipped_truth_groups, s.recall) == (1, 0, 1, 1.0)  # {c,d} not counted as FN
    none = compat.score_frame([["a", "b"]], [])
    assert none.f1 == compat.F1_FLOOR == 0.01
    miss = compat.score_frame([["a", "b", "c"]], [["a", "x"], ["y", "z"]])
    # best overlap 1/3 < 2/3: FN; {a,x} used anyway, {y,z} is FP
    assert (miss.tp, miss.fp, miss.fn, miss.f1) == (0, 1, 1, 0.01)


def test_compat_first_cluster_wins_ties():
    s = compat.score_frame([["a", "b", "c", "d"]], [["a", "b", "x"], ["c", "d", "y"]])
    # overlap 2 each: the first is chosen, 2/4 < 2/3 -> FN, the second is an FP
    assert (s.tp, s.fp, s.fn) == (0, 1, 1)


def test_compat_skips_frames_like_growl():
    truths = [[], [["1", "2"]], [["1", "2"]]]
    dets = [[["1", "2"]], [["1", "2"]], [["1", "2"]]]
    ids = [["1", "2", "3"], ["1", "2", "3"], ["3", "1", "2"]]
    s = compat.score_frames(truths, dets, ids=ids)
    assert s.frames == 1 and s.skipped_frames == {"no_truth_group": 1, "last_person_singleton": 1}
    assert s.f1 == 1.0
    assert compat.score_frames(truths, dets).frames == 2  # without ids only the first skip applies


def test_compat_mean_of_frame_f1():
    truths = [[["a", "b"]], [["a", "b"], ["c", "d"]]]
    dets = [[["a", "b"]], [["a", "b"], ["e", "f"]]]
    s = compat.score_frames(truths, dets)
    # frame 2: {a,b} TP, {c,d} has no overlapping cluster (dropped), {e,f} FP -> P 1/2, R 1, F1 2/3
    assert s.f1 == pytest.approx((1 + 2 / 3) / 2)


def test_clusters_from_asymmetric_pair_labels_use_connected_components():
    ids = ["0", "1", "2", "3"]
    labels = np.zeros((4, 4), int)
    labels[0, 1] = labels[2, 1] = 1  # GROWL's star labelling would give {0} and {1, 2}
    assert [set(g) for g in compat.clusters_from_pair_labels(ids, labels)] == [{"0", "1", "2"}]
    assert connected_components(np.eye(3, dtype=bool)).tolist() == [0, 1, 2]
    assert groups_from_adjacency(["a", "b"], np.zeros((2, 2), bool)) == ()


# --- "everyone in one group" on Cocktail Party ------------------------------------------------


@pytest.mark.shared_data
def test_one_group_is_perfect_for_growl_scorer_but_not_for_setti():
    frames = read_frames(dataset("cocktail_party"))
    truths = [f.groups for f in frames]
    one = [[f.ids] for f in frames]
    assert compat.score_frames(truths, one, ids=[f.ids for f in frames]).f1 == 1.0
    assert score_frames(truths, one, TWO_THIRDS).f1 == pytest.approx(0.744, abs=0.0015)
    assert score_frames(truths, one, 1.0).f1 < 0.5
