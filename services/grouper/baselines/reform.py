"""REFORM (Hedayati, Muehlbradt, Szafir, Andrist, IROS 2020): classify every pair, then rebuild groups.

No REFORM code is public; this follows REFERENCES.md §3:

* Pair features: distance d_ij (metres) and the effort angle
  ε_ij = |wrap(θ_i − φ_ij)| + |wrap(θ_j − φ_ji)|, with φ_ij the bearing from i to j: how far the two
  must turn to face each other (0 when face to face, 2π when back to back). Both are symmetric in
  (i, j). DANTE's ``convert_to_effort_angle`` is deliberately not used.
* Classifiers (DANTE's baseline grid), all in numpy: logistic regression with C in 1e-4 … 1e7,
  inverse-distance weighted KNN with k in 1 … 9, bagged CART trees with 5 … 38 estimators in steps
  of 3. A pair is "same group" iff its probability is >= 0.5.
* The classifier (``classifier=auto``, or one kind) and its hyperparameter are chosen by Setti F1
  at T = 1 on the validation frames (the last contiguous 20 % of the training frames when none are
  given); the chosen model is then refitted on training + validation pairs (``refit``). With
  ``tune=false`` the given kind and ``C`` / ``k`` / ``n_estimators`` are used as they are.
* Greedy reconstruction (DANTE's ``naive_group`` without its random-noise bug): A = predicted
  same-group matrix with a unit diagonal; repeatedly take the pair i < j with the largest overlap
  A_i · A_j; stop when it is <= 0, else emit {k : A_ik or A_jk}, remove those people, repeat.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from common.group_metric import score_frames
from common.scene import Frame, Group, wrap_angle
from services.grouper.baselines.base import Baseline
from services.grouper.baselines.classifiers import BaggedTrees, LogisticRegression, WeightedKNN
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
        groups.append(tuple(ids[k] for k in members))
        a[members, :] = 0.0
        a[:, members] = 0.0
    return tuple(groups)


def _stack(frames: Sequence[Frame]) -> tuple[np.ndarray, np.ndarray]:
    feats = [pair_features(f) for f in frames if len(f) >= 2]
    labels = [pair_labels(f) for f in frames if len(f) >= 2]
    if not feats:
        return np.zeros((0, 2)), np.zeros(0)
    return np.concatenate(feats), np.concatenate(labels)


def _build(kind: str, value: float, seed: int):
    if kind == "logistic":
        return LogisticRegression(C=value)
    if kind == "knn":
        return WeightedKNN(k=int(value), seed=seed)
    if kind == "trees":
        return BaggedTrees(n_estimators=int(value), seed=seed)
    raise ValueError(f"unknown reform classifier '{kind}' (known: {', '.join(CLASSIFIERS)})")


class REFORM(Baseline):
    name = "reform"
    params = {"classifier": "auto", "C": 1.0, "k": 5, "n_estimators": 20, "tune": True, "refit": True, "seed": 0}

    def __init__(self, **kwargs: Any) -> None:
        self.model_ = None
        self.classifier_kind_: str | None = None
        self.selection_: list[dict[str, Any]] = []
        super().__init__(**kwargs)

    @property
    def model_id(self) -> str:
        """Classifier kind and the one hyperparameter that matters for it, e.g. ``reform(trees, n_estimators=11)``."""
        kind = self.classifier_kind_ or self.classifier
        if kind == "auto":
            return f"reform(auto, seed={self.seed}, unfitted)"
        key = {"logistic": "C", "knn": "k", "trees": "n_estimators"}[kind]
        return f"reform({kind}, {key}={getattr(self, key)!r}, seed={self.seed})"

    def set_params(self, **kwargs: Any) -> "REFORM":
        super().set_params(**kwargs)
        if self.classifier not in CLASSIFIERS:
            raise ValueError(f"unknown reform classifier '{self.classifier}' (known: {', '.join(CLASSIFIERS)})")
        return self

    # -- training ---------------------------------------------------------------------------------
    def fit(self, frames: Sequence[Frame], validation: Sequence[Frame] | None = None) -> "REFORM":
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
        if self.tune and val:
            self.selection_ = self._select(kinds, X, y, val)
            best = max(self.selection_, key=lambda c: c["val_f1_T1"])  # first maximum: simplest wins ties
            self.classifier_kind_ = best["classifier"]
            self._set_value(best["classifier"], best["value"])
        else:
            self.classifier_kind_ = kinds[0]
        if self.refit and val:
            Xv, yv = _stack(val)
            X, y = np.concatenate([X, Xv]), np.concatenate([y, yv])
        self.model_ = _build(self.classifier_kind_, self._value(self.classifier_kind_), self.seed).fit(X, y)
        return self

    def _value(self, kind: str) -> float:
        return {"logistic": self.C, "knn": self.k, "trees": self.n_estimators}[kind]

    def _set_value(self, kind: str, value: float) -> None:
        if kind == "logistic":
            self.C = float(value)
        elif kind == "knn":
            self.k = int(value)
        else:
            self.n_estimators = int(value)

    def _select(self, kinds, X, y, val: Sequence[Frame]) -> list[dict[str, Any]]:
        """Validation F1 (Setti, T = 1) of every classifier / hyperparameter on the grid."""
        Xv, _ = _stack(val)
        truths = [f.groups for f in val]
        results = []
        for kind in kinds:
            if kind == "logistic":
                probs = {c: LogisticRegression(C=c).fit(X, y).predict_proba(Xv) for c in C_GRID}
            elif kind == "knn":
                probs = WeightedKNN(k=max(K_GRID), seed=self.seed).fit(X, y).predict_proba_grid(Xv, list(K_GRID))
            else:
                probs = BaggedTrees(max(TREES_GRID), seed=self.seed).fit(X, y).predict_proba_grid(Xv, list(TREES_GRID))
            for value, p in probs.items():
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
        if self.model_ is None:
            raise ValueError("reform is not fitted: train it first (e.g. predict --train FILE)")
        n = len(frame)
        if n < 2:
            return np.zeros((n, n))
        return _square(self.model_.predict_proba(pair_features(frame)), n)

    def predict(self, frame: Frame) -> tuple[Group, ...]:
        probs = self.pair_probabilities(frame)
        if len(frame) < 2:
            return ()
        return greedy_groups(frame.ids, probs >= 0.5)


def _square(upper_values: np.ndarray, n: int) -> np.ndarray:
    out = np.zeros((n, n))
    i, j = pair_index(n)
    out[i, j] = upper_values
    out[j, i] = upper_values
    return out
