"""REFORM: pair features, the numpy classifiers, greedy reconstruction and validation-only selection."""

import math

import numpy as np
import pytest

from common.group_metric import score_frames
from common.scene import Frame, Person
from common.scene_io import read_frames
from services.grouper.baselines.classifiers import BaggedTrees, DecisionTree, LogisticRegression, WeightedKNN
from services.grouper.baselines.classifiers.bagged_trees import Binner
from services.grouper.baselines.reform import greedy_groups, pair_features
from services.grouper.methods import make_method
from tests.conftest import dataset


def _frame(*people, groups=()):
    return Frame("f", tuple(Person(str(k), x, y, math.radians(t)) for k, (x, y, t) in enumerate(people)), groups)


@pytest.mark.parametrize(
    "a, b, effort",
    [
        ((0, 0, 0), (1, 0, 180), 0.0),  # face to face
        ((0, 0, 180), (1, 0, 0), 2 * math.pi),  # back to back
        ((0, 0, 90), (1, 0, 90), math.pi),  # side by side, both facing +y: a quarter turn each
        ((0, 0, 0), (1, 0, 0), math.pi),  # one faces the other's back
        ((0, 0, 45), (2, 0, 180), math.pi / 4),
    ],
)
def test_effort_angle(a, b, effort):
    d, e = pair_features(_frame(a, b))[0]
    assert d == pytest.approx(math.dist(a[:2], b[:2]))
    assert e == pytest.approx(effort, abs=1e-9)
    assert pair_features(_frame(b, a))[0] == pytest.approx([d, e])  # symmetric


def test_greedy_reconstruction():
    ids = list("abcdef")
    same = np.zeros((6, 6), bool)
    for i, j in [(0, 1), (1, 2), (0, 2), (3, 4)]:
        same[i, j] = same[j, i] = True
    assert [set(g) for g in greedy_groups(ids, same)] == [{"a", "b", "c"}, {"d", "e"}]
    assert greedy_groups(ids, np.zeros((6, 6), bool)) == ()
    # a chain a-b, b-c: the pair with the largest overlap (a,b share a and b) takes b's neighbours too
    chain = np.zeros((3, 3), bool)
    chain[0, 1] = chain[1, 0] = chain[1, 2] = chain[2, 1] = True
    assert [set(g) for g in greedy_groups(list("abc"), chain)] == [{"a", "b", "c"}]


def test_logistic_regression_reaches_the_regularised_optimum():
    rng = np.random.default_rng(0)
    X = rng.normal(size=(400, 2))
    y = (X @ [1.5, -2.0] + 0.3 + rng.normal(scale=0.8, size=400) > 0).astype(float)
    for C in (1e-3, 1.0, 1e7):
        m = LogisticRegression(C=C).fit(X, y)
        Z = np.hstack([(X - m.mean_) / m.scale_, np.ones((400, 1))])
        p = m.predict_proba(X)
        grad = C * Z.T @ (p - y) + np.r_[m.coef_[:-1], 0.0]
        assert np.abs(grad).max() < 1e-6 * max(1.0, C)
    assert ((LogisticRegression(1.0).fit(X, y).predict_proba(X) >= 0.5) == y).mean() > 0.8


def test_knn_matches_brute_force_and_weights_by_inverse_distance():
    rng = np.random.default_rng(1)
    X = rng.normal(size=(300, 2))
    y = (rng.random(300) < 0.4).astype(float)
    Q = rng.normal(size=(50, 2))
    m = WeightedKNN(k=4).fit(X, y)
    Zx, Zq = (X - m.mean_) / m.scale_, (Q - m.mean_) / m.scale_
    d = np.linalg.norm(Zq[:, None] - Zx[None], axis=-1)
    idx = np.argsort(d, axis=1)[:, :4]
    w = 1 / np.take_along_axis(d, idx, 1)
    expected = (w * y[idx]).sum(1) / w.sum(1)
    assert m.predict_proba(Q) == pytest.approx(expected, abs=1e-4)
    assert m.predict_proba(X[:5]) == pytest.approx(y[:5])  # a query on a training point copies its label
    grid = m.predict_proba_grid(Q, [1, 4])
    assert grid[4] == pytest.approx(expected, abs=1e-4)


def test_pruned_knn_search_is_exact():
    """Many training points and queries, some far outside the training range: pruning must not change kNN."""
    rng = np.random.default_rng(4)
    X = rng.normal(size=(4000, 2)) * [3, 1] + [5, 2]
    m = WeightedKNN(k=6).fit(X, (rng.random(4000) < 0.3).astype(float))
    Q = np.vstack([rng.normal(size=(600, 2)) * [3, 1] + [5, 2], rng.uniform(-30, 40, (200, 2))])
    dist, _ = m.neighbours(Q, 6)
    Zx, Zq = (X - m.mean_) / m.scale_, (Q - m.mean_) / m.scale_
    ref = np.sort(np.linalg.norm(Zq[:, None] - Zx[None], axis=-1), axis=1)[:, :6]
    assert dist == pytest.approx(ref, abs=2e-3)


def test_tree_fits_a_step_and_bagging_averages_prefixes():
    rng = np.random.default_rng(2)
    X = rng.uniform(0, 1, size=(2000, 2))
    y = ((X[:, 0] > 0.3) & (X[:, 1] < 0.6)).astype(float)
    binner = Binner(64).fit(X)
    B = binner.transform(X)
    tree = DecisionTree(max_depth=8).fit_binned(B, y, np.ones(len(y)), 64)
    assert ((tree.predict_binned(B) >= 0.5) == y).mean() > 0.98
    bag = BaggedTrees(n_estimators=7, seed=3).fit(X, y)
    Q = rng.uniform(0, 1, size=(500, 2))
    grid = bag.predict_proba_grid(Q, [1, 7])
    assert grid[7] == pytest.approx(bag.predict_proba(Q))
    qb = bag.binner_.transform(Q)
    assert grid[1] == pytest.approx(bag.trees_[0].predict_binned(qb))
    yq = ((Q[:, 0] > 0.3) & (Q[:, 1] < 0.6)).astype(float)
    assert ((grid[7] >= 0.5) == yq).mean() > 0.95


def test_reform_learns_cocktail_party_and_selects_on_validation():
    frames = read_frames(dataset("cocktail_party"))
    train, val, test = frames[:160], frames[160:224], frames[256:]
    est = make_method("reform").fit(train, validation=val)
    kinds = {c["classifier"] for c in est.selection_}
    assert kinds == {"logistic", "knn", "trees"} and len(est.selection_) == 12 + 9 + 12
    best = max(c["val_f1_T1"] for c in est.selection_)
    assert est.classifier_kind_ in est.model_id and best > 0.4
    truths = [f.groups for f in test]
    f1 = score_frames(truths, [est.predict(f) for f in test]).f1
    one_group = score_frames(truths, [[f.ids] for f in test]).f1
    assert f1 > 0.7 and f1 > one_group
    probs = est.pair_probabilities(test[0])
    assert probs.shape == (len(test[0]),) * 2 and np.allclose(probs, probs.T)
    assert probs.min() >= 0 and probs.max() <= 1 and np.all(np.diag(probs) == 0)


def test_reform_fixed_classifier_and_errors():
    frames = read_frames(dataset("cocktail_party"))[:40]
    est = make_method("reform", classifier="knn", k="3", tune="false").fit(frames)
    assert est.model_id == "reform(knn, k=3, seed=0)" and est.sha256 == ""
    with pytest.raises(ValueError, match="not fitted"):
        make_method("reform").predict(frames[0])
    with pytest.raises(ValueError, match="unknown reform classifier 'svm'"):
        make_method("reform", classifier="svm")
    with pytest.raises(ValueError, match="tune=false needs classifier"):
        make_method("reform", tune=False).fit(frames)
