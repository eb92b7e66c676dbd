"""REFORM (Hedayati, Muehlbradt, Szafir, Andrist, IROS 2020): classify every pair, then rebuild groups.

No REFORM code is public; this follows docs/REFERENCES.md §3:

* Pair features: distance d_ij (metres) and the effort angle
  ε_ij = |wrap(θ_i − φ_ij)| + |wrap(θ_j − φ_ji)|, with φ_ij the bearing from i to j: how far the two
  must turn to face each other (0 when face to face, 2π when back to back). Both are symmetric in
  (i, j). DANTE's ``convert_to_effort_angle`` is deliberately not used.
* Classifiers (DANTE's baseline grid), from scikit-learn: logistic regression with C in 1e-4 … 1e7
  and inverse-distance weighted kNN with k in 1 … 9, both on standardised features, and bagged
  CART trees (depth <= 16) with 5 … 38 estimators in steps of 3. A pair is "same group" iff its
  probability is >= 0.5.
* The classifier (``classifier=auto``, or one kind) and its hyperparameter are chosen by Setti F1
  at T = 1 on the validation frames (the last contiguous 20 % of the training frames when none are
  given); the chosen model is then refitted on training + validation pairs (``refit``). With
  ``tune=false`` the given kind and ``C`` / ``k`` / ``n_estimators`` are used as they are.
* Greedy reconstruction (DANTE's ``naive_group`` without its random-noise bug): A = predicted
  same-group matrix with a unit diagonal; repeatedly take the pair i < j with the largest overlap
  A_i · A_j; stop when it is <= 0, else emit {k : A_ik or A_jk}, remove those people, repeat.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from sklearn.base import ClassifierMixin
from sklearn.ensemble import BaggingClassifier
from sklearn.linear_model import LogisticRegression
from sklearn.neighbors import KNeighborsClassifier
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.tree import DecisionTreeClassifier
from sklearn.utils.validation import check_is_fitted

from common.angles import wrap_angle
from common.group_metric import score_frames
from common.scene import Frame, Group
from services.grouper.baselines.base import Baseline
from services.grouper.protocols import temporal_holdout

C_GRID = tuple(10.0**e for e in range(-4, 8))
K_GRID = tuple(range(1, 10))
TREES_GRID = tuple(range(5, 39, 3))
CLASSIFIERS = ("auto", "logistic", "knn", "trees")


def pair_index(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices (i, j), i < j, of all unordered pairs of n people."""
    return np.triu_indices(n, k=1)


def pair_features(frame: Frame) -> np.ndarray:
    """Features of the pairs i < j (``pair_index`` order): (n(n−1)/2, 2) = [distance m, effort rad]."""
    pos = frame.positions()
    theta = frame.orientations()
    i, j = pair_index(len(frame))
    delta = pos[j] - pos[i]
    dist = np.hypot(delta[:, 0], delta[:, 1])
    bearing_ij = np.arctan2(delta[:, 1], delta[:, 0])
    effort = np.abs(wrap_angle(theta[i] - bearing_ij)) + np.abs(wrap_angle(theta[j] - (bearing_ij + np.pi)))
    return np.stack([dist, effort], axis=1)


def pair_labels(frame: Frame) -> np.ndarray:
    """Ground-truth same-group labels of the pairs i < j, (n(n−1)/2,) float 0/1."""
    i, j = pair_index(len(frame))
    return frame.same_group_matrix()[i, j].astype(np.float64)


def greedy_groups(ids: Sequence[str], same: np.ndarray) -> tuple[Group, ...]:
    """Greedy reconstruction from a symmetric boolean same-group matrix (see module docstring)."""
    n = len(ids)
    a = np.asarray(same, dtype=np.float32).copy()
    np.fill_diagonal(a, 1.0)
    upper = np.triu(np.ones((n, n), dtype=bool), k=1)
    groups = []
    while n >= 2:
        overlap = np.where(upper, a @ a.T, -1.0)
        flat = int(np.argmax(overlap))
        if overlap.flat[flat] <= 0:
            break
        i, j = divmod(flat, n)
        members = np.flatnonzero((a[i] > 0) | (a[j] > 0))
        groups.append(tuple(ids[int(k)] for k in members))
        a[members, :] = 0.0
        a[:, members] = 0.0
    return tuple(groups)


def _stack(frames: Sequence[Frame]) -> tuple[np.ndarray, np.ndarray]:
    feats = [pair_features(f) for f in frames if len(f) >= 2]
    labels = [pair_labels(f) for f in frames if len(f) >= 2]
    if not feats:
        return np.zeros((0, 2)), np.zeros(0)
    return np.concatenate(feats), np.concatenate(labels)


# The kNN classifier is fitted on at most this many pairs (drawn with the estimator's seed): it keeps
# the stored model and each frame's neighbour search small (SALSA gives ~90 000 training pairs).
KNN_MAX_TRAIN = 10000
TREE_MAX_DEPTH = 16
HYPERPARAMETER = {"logistic": "C", "knn": "k", "trees": "n_estimators"}


def build_classifier(kind: str, value: float, seed: int) -> ClassifierMixin:
    """An unfitted scikit-learn classifier of ``kind`` with its one hyperparameter set to ``value``.

    Logistic regression and kNN see standardised features (distance in metres and effort in
    radians have different scales); the trees do not need it.
    """
    if kind == "logistic":
        # the Newton solver suits two features and many pairs, and converges up to C = 1e7
        return make_pipeline(StandardScaler(), LogisticRegression(C=float(value), solver="newton-cholesky"))
    if kind == "knn":
        return make_pipeline(StandardScaler(), KNeighborsClassifier(n_neighbors=int(value), weights="distance"))
    if kind == "trees":
        return BaggingClassifier(DecisionTreeClassifier(max_depth=TREE_MAX_DEPTH), n_estimators=int(value), random_state=seed)
    raise ValueError(f"unknown reform classifier '{kind}' (known: {', '.join(CLASSIFIERS)})")


def positive_probability(model: ClassifierMixin, X: np.ndarray) -> np.ndarray:
    """P(same group) per row; 0 where the training pairs held no positive at all."""
    classes = list(model.classes_)
    if 1.0 not in classes:
        return np.zeros(len(X))
    return model.predict_proba(X)[:, classes.index(1.0)]


def _knn_sample(X: np.ndarray, y: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
    if len(X) <= KNN_MAX_TRAIN:
        return X, y
    keep = np.random.default_rng(seed).choice(len(X), KNN_MAX_TRAIN, replace=False)
    return X[keep], y[keep]


def fit_classifier(kind: str, value: float, seed: int, X: np.ndarray, y: np.ndarray) -> ClassifierMixin:
    if kind == "knn":
        X, y = _knn_sample(X, y, seed)
    return build_classifier(kind, value, seed).fit(X, y)


def grid_probabilities(kind: str, seed: int, X: np.ndarray, y: np.ndarray, Xv: np.ndarray) -> dict[float, np.ndarray]:
    """P(same group) of the validation pairs ``Xv`` for every grid value of ``kind``'s hyperparameter.

    The bagged trees grow with ``warm_start``: the model with m trees is the first m trees of the
    largest one (scikit-learn draws tree i's seed the same way either way), so the grid costs one
    fit of the largest ensemble.
    """
    if kind == "logistic":
        return {c: positive_probability(fit_classifier(kind, c, seed, X, y), Xv) for c in C_GRID}
    if kind == "knn":
        return {k: positive_probability(fit_classifier(kind, k, seed, X, y), Xv) for k in K_GRID}
    if kind == "trees":
        bag = build_classifier(kind, TREES_GRID[0], seed)
        bag.set_params(warm_start=True)
        out: dict[float, np.ndarray] = {}
        for m in TREES_GRID:
            bag.set_params(n_estimators=m).fit(X, y)
            out[m] = positive_probability(bag, Xv)
        return out
    raise ValueError(f"unknown reform classifier '{kind}' (known: {', '.join(CLASSIFIERS)})")


class REFORM(Baseline):
    """Pair classifier + greedy reconstruction.

    Fitted attributes: ``classifier_`` (the scikit-learn model), ``classifier_kind_`` and
    ``classifier_value_`` (its kind and hyperparameter), ``selection_`` (validation scores of every
    grid point; empty without tuning).
    """

    name = "reform"

    def __init__(
        self,
        classifier: str = "auto",
        C: float = 1.0,
        k: int = 5,
        n_estimators: int = 20,
        tune: bool = True,
        refit: bool = True,
        seed: int = 0,
    ) -> None:
        self.classifier = classifier
        self.C = C
        self.k = k
        self.n_estimators = n_estimators
        self.tune = tune
        self.refit = refit
        self.seed = seed

    def check_params(self) -> None:
        if self.classifier not in CLASSIFIERS:
            raise ValueError(f"unknown reform classifier '{self.classifier}' (known: {', '.join(CLASSIFIERS)})")

    @property
    def model_id(self) -> str:
        """Classifier kind and the one hyperparameter that matters for it, e.g. ``reform(trees, n_estimators=11, seed=0)``."""
        if hasattr(self, "classifier_kind_"):
            kind, value = self.classifier_kind_, self.classifier_value_
        elif self.classifier != "auto":
            kind, value = self.classifier, self._given_value(self.classifier)
        else:
            return f"reform(auto, seed={self.seed}, unfitted)"
        return f"reform({kind}, {HYPERPARAMETER[kind]}={value!r}, seed={self.seed})"

    def _given_value(self, kind: str) -> float | int:
        """The constructor's hyperparameter for ``kind``, typed as the grid's values."""
        if kind == "logistic":
            return float(self.C)
        return int(self.k if kind == "knn" else self.n_estimators)

    # -- training ---------------------------------------------------------------------------------
    def fit(self, frames: Sequence[Frame], validation: Sequence[Frame] | None = None) -> REFORM:
        self.check_params()
        frames = list(frames)
        if validation:
            train, val = frames, list(validation)
        else:
            train, val = temporal_holdout(frames)
        X, y = _stack(train)
        if len(X) == 0:
            raise ValueError("reform needs training frames with at least two people")
        kinds = ("logistic", "knn", "trees") if self.classifier == "auto" else (self.classifier,)
        if not self.tune and self.classifier == "auto":
            raise ValueError("reform with tune=false needs classifier=logistic|knn|trees")
        selection: list[dict[str, Any]] = []
        if self.tune and val:
            selection = self._select(kinds, X, y, val)
            best = max(selection, key=lambda c: c["val_f1_T1"])  # first maximum: simplest wins ties
            kind = best["classifier"]
            value: float | int = float(best["value"]) if kind == "logistic" else int(best["value"])
        else:
            kind, value = kinds[0], self._given_value(kinds[0])
        if self.refit and val:
            Xv, yv = _stack(val)
            X, y = np.concatenate([X, Xv]), np.concatenate([y, yv])
        self.classifier_ = fit_classifier(kind, value, self.seed, X, y)
        self.classifier_kind_, self.classifier_value_, self.selection_ = kind, value, selection
        return self

    def _select(self, kinds: Sequence[str], X: np.ndarray, y: np.ndarray, val: Sequence[Frame]) -> list[dict[str, Any]]:
        """Validation F1 (Setti, T = 1) of every classifier / hyperparameter on the grid."""
        Xv, _ = _stack(val)
        truths = [f.groups for f in val]
        results = []
        for kind in kinds:
            for value, p in grid_probabilities(kind, self.seed, X, y, Xv).items():
                preds = self._groups_from_pair_probs(val, p)
                results.append(
                    {
                        "classifier": kind,
                        "value": float(value),
                        "val_f1_T1": score_frames(truths, preds, 1.0).f1,
                        "val_f1_T23": score_frames(truths, preds, 2.0 / 3.0).f1,
                    }
                )
        return results

    @staticmethod
    def _groups_from_pair_probs(frames: Sequence[Frame], probs: np.ndarray) -> list[tuple[Group, ...]]:
        out, at = [], 0
        for f in frames:
            n = len(f)
            m = n * (n - 1) // 2
            out.append(greedy_groups(f.ids, _square(probs[at : at + m], n) >= 0.5) if n >= 2 else ())
            at += m
        return out

    # -- inference --------------------------------------------------------------------------------
    def pair_probabilities(self, frame: Frame) -> np.ndarray:
        """Same-group probability of every pair, (n, n), symmetric, zero diagonal."""
        check_is_fitted(self, "classifier_", msg="reform is not fitted: train it first (e.g. predict --train FILE)")
        n = len(frame)
        if n < 2:
            return np.zeros((n, n))
        return _square(positive_probability(self.classifier_, pair_features(frame)), n)

    def predict(self, frame: Frame) -> tuple[Group, ...]:
        return self.predict_with_probabilities(frame)[0]

    def predict_with_probabilities(self, frame: Frame) -> tuple[tuple[Group, ...], np.ndarray]:
        """Groups and pair probabilities from one classifier pass (the groups threshold them at 0.5)."""
        probs = self.pair_probabilities(frame)
        if len(frame) < 2:
            return (), probs
        return greedy_groups(frame.ids, probs >= 0.5), probs


def _square(upper_values: np.ndarray, n: int) -> np.ndarray:
    out = np.zeros((n, n))
    i, j = pair_index(n)
    out[i, j] = upper_values
    out[j, i] = upper_values
    return out
