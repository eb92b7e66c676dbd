"""REFORM: pair features, its scikit-learn classifiers, greedy reconstruction and validation-only selection."""

import math

import numpy as np
import pytest

from common.group_metric import score_frames
from common.scene import Frame, Person
from common.scene_io import read_frames
from services.grouper.baselines import reform
from services.grouper.baselines.reform import greedy_groups, pair_features
from services.grouper.methods import make_method
from tests.conftest import dataset


def _frame(*people, groups=()):
    return Frame("f", tuple(Person(str(k), x, y, math.radians(t)) for k, (x, y, t) in enumerate(people)), groups)


@pytest.mark.parametrize(
    ("a", "b", "effort"),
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


def _pairs(seed: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = rng.uniform(0, 1, size=(n, 2)) * [4.0, 2 * math.pi]  # metres, radians: different scales
    y = ((X[:, 0] < 1.5) & (X[:, 1] < 2.5)).astype(float)
    return X, y


def test_classifiers_see_the_given_hyperparameter_and_learn_pairs():
    X, y = _pairs(0, 3000)
    Q, yq = _pairs(1, 500)
    for kind, value in (("logistic", 10.0), ("knn", 4), ("trees", 8)):
        model = reform.fit_classifier(kind, value, 0, X, y)
        assert (
            model.get_params()[
                {"logistic": "logisticregression__C", "knn": "kneighborsclassifier__n_neighbors", "trees": "n_estimators"}[kind]
            ]
            == value
        )
        p = reform.positive_probability(model, Q)
        assert p.shape == (500,) and p.min() >= 0 and p.max() <= 1
        assert ((p >= 0.5) == yq).mean() > 0.9, kind
    with pytest.raises(ValueError, match="unknown reform classifier 'svm'"):
        reform.build_classifier("svm", 1.0, 0)


def test_knn_is_fitted_on_a_seeded_sample_of_large_training_sets():
    X, y = _pairs(2, reform.KNN_MAX_TRAIN + 500)
    model = reform.fit_classifier("knn", 3, 0, X, y)
    assert model[-1].n_samples_fit_ == reform.KNN_MAX_TRAIN
    again = reform.fit_classifier("knn", 3, 0, X, y)
    Q, _ = _pairs(3, 50)
    assert np.array_equal(reform.positive_probability(model, Q), reform.positive_probability(again, Q))


def test_the_tree_grid_equals_ensembles_fitted_at_each_size():
    """The warm-started grid gives the probabilities of a fresh ensemble of each size."""
    X, y = _pairs(4, 1500)
    Q, _ = _pairs(5, 200)
    grid = reform.grid_probabilities("trees", 7, X, y, Q)
    assert sorted(grid) == list(reform.TREES_GRID)
    for m in (reform.TREES_GRID[0], reform.TREES_GRID[3], reform.TREES_GRID[-1]):
        fresh = reform.fit_classifier("trees", m, 7, X, y)
        assert np.allclose(grid[m], reform.positive_probability(fresh, Q))


def test_a_training_set_without_positives_scores_zero():
    X, _ = _pairs(6, 200)
    model = reform.fit_classifier("trees", 5, 0, X, np.zeros(200))
    assert np.array_equal(reform.positive_probability(model, X[:10]), np.zeros(10))


@pytest.mark.shared_data
def test_reform_learns_cocktail_party_and_selects_on_validation():
    frames = read_frames(dataset("cocktail_party"))
    train, val, test = frames[:160], frames[160:224], frames[256:]
    est = make_method("reform").fit(train, validation=val)
    kinds = {c["classifier"] for c in est.selection_}
    assert kinds == {"logistic", "knn", "trees"} and len(est.selection_) == 12 + 9 + 12
    best = max(c["val_f1_T1"] for c in est.selection_)
    assert est.classifier_kind_ in est.model_id and best > 0.4
    chosen = max(est.selection_, key=lambda c: c["val_f1_T1"])
    assert (est.classifier_kind_, float(est.classifier_value_)) == (chosen["classifier"], chosen["value"])
    assert (est.C, est.k, est.n_estimators) == (1.0, 5, 20)  # the parameters are not overwritten
    truths = [f.groups for f in test]
    f1 = score_frames(truths, [est.predict(f) for f in test]).f1
    one_group = score_frames(truths, [[f.ids] for f in test]).f1
    assert f1 > 0.7 and f1 > one_group
    probs = est.pair_probabilities(test[0])
    assert probs.shape == (len(test[0]),) * 2 and np.allclose(probs, probs.T)
    assert probs.min() >= 0 and probs.max() <= 1 and np.all(np.diag(probs) == 0)


@pytest.mark.shared_data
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
