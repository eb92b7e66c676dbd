"""k-nearest-neighbour classifier with inverse-distance weights (scikit-learn's ``weights="distance"``).

P(y = 1 | x) = Σ_{j ∈ kNN(x)} y_j / d_j / Σ_j 1 / d_j; when some neighbours are at distance 0 only
they vote. Features are standardised with the training mean and std. To keep memory and time
bounded the training set is subsampled (with a fixed seed) to ``max_train`` points.

The search is exact brute force, pruned along the first feature: training points are sorted by it,
queries are processed in chunks sorted by it, and a chunk only compares against the training points
whose first feature lies within the chunk's range widened by an upper bound on its k-th neighbour
distance (taken from a first pass over the points inside the range).
"""

from __future__ import annotations

import numpy as np

_CHUNK = 64


class WeightedKNN:
    def __init__(self, k: int = 5, max_train: int = 10000, seed: int = 0) -> None:
        self.k = int(k)
        self.max_train = int(max_train)
        self.seed = seed

    def fit(self, X: np.ndarray, y: np.ndarray) -> "WeightedKNN":
        X = np.asarray(X, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        if len(X) > self.max_train:
            keep = np.random.default_rng(self.seed).choice(len(X), self.max_train, replace=False)
            X, y = X[keep], y[keep]
        self.mean_ = X.mean(axis=0)
        self.scale_ = X.std(axis=0)
        self.scale_[self.scale_ == 0] = 1.0
        Z = (X - self.mean_) / self.scale_
        order = np.argsort(Z[:, 0], kind="stable")
        self.X_ = Z[order].astype(np.float32)
        self.y_ = y[order]
        self.first_ = self.X_[:, 0].astype(np.float64)
        sq = np.einsum("nf,nf->n", self.X_, self.X_)
        # ‖q − x‖² = [q, 1, ‖q‖²] · [−2x, ‖x‖², 1]: one matrix product, no (M, N, F) temporaries
        self.aug_ = np.hstack([-2.0 * self.X_, sq[:, None], np.ones((len(self.X_), 1), np.float32)])
        return self

    def _d2(self, q_aug: np.ndarray, lo: int, hi: int) -> np.ndarray:
        return q_aug @ self.aug_[lo:hi].T  # a row slice stays BLAS-friendly; may be slightly < 0

    def neighbours(self, X: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Distances and labels of the k nearest training points, sorted nearest first, each (M, k)."""
        Q = ((np.asarray(X, dtype=np.float64) - self.mean_) / self.scale_).astype(np.float32)
        n = len(self.X_)
        k = min(k, n)
        order = np.argsort(Q[:, 0], kind="stable")
        dist = np.empty((len(Q), k))
        labels = np.empty((len(Q), k))
        for start in range(0, len(Q), _CHUNK):
            rows = order[start : start + _CHUNK]
            q = Q[rows]
            q_aug = np.hstack([q, np.ones((len(q), 1), np.float32), np.einsum("mf,mf->m", q, q)[:, None]])
            a, b = float(q[:, 0].min()), float(q[:, 0].max())
            # first pass: points within [a, b] plus k on each side give every query >= k candidates
            lo = max(0, int(np.searchsorted(self.first_, a, side="left")) - k)
            hi = min(n, int(np.searchsorted(self.first_, b, side="right")) + k)
            if hi - lo < n // 2:  # worth pruning; else search everything at once
                kth = np.partition(self._d2(q_aug, lo, hi), k - 1, axis=1)[:, k - 1].max()
                bound = np.sqrt(max(float(kth), 0.0)) + 1e-4
                lo = int(np.searchsorted(self.first_, a - bound, side="left"))
                hi = int(np.searchsorted(self.first_, b + bound, side="right"))
            else:
                lo, hi = 0, n
            d2 = self._d2(q_aug, lo, hi)
            idx = np.argpartition(d2, k - 1, axis=1)[:, :k] if k < d2.shape[1] else np.tile(np.arange(k), (len(q), 1))
            part = np.take_along_axis(d2, idx, axis=1)
            srt = np.argsort(part, axis=1, kind="stable")
            dist[rows] = np.sqrt(np.maximum(np.take_along_axis(part, srt, axis=1), 0.0))
            labels[rows] = self.y_[lo + np.take_along_axis(idx, srt, axis=1)]
        return dist, labels

    @staticmethod
    def _vote(dist: np.ndarray, labels: np.ndarray) -> np.ndarray:
        exact = dist <= 1e-6  # float32 distances: treat a query on a training point as exact
        with np.errstate(divide="ignore"):
            w = np.where(exact.any(axis=1, keepdims=True), exact.astype(np.float64), 1.0 / dist)
        return (w * labels).sum(axis=1) / w.sum(axis=1)

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        return self._vote(*self.neighbours(X, self.k))

    def predict_proba_grid(self, X: np.ndarray, ks: list[int]) -> dict[int, np.ndarray]:
        """Probabilities for each k in ``ks`` from one neighbour search."""
        dist, labels = self.neighbours(X, max(ks))
        return {k: self._vote(dist[:, :k], labels[:, :k]) for k in ks}
