"""L2-regularised logistic regression fitted by Newton's method (IRLS).

Objective, as scikit-learn's: C · Σ_n log-loss(y_n, σ(w·x_n + b)) + ½‖w‖², the intercept b not
penalised. Features are standardised with the training mean and std first.
"""

from __future__ import annotations

import numpy as np


def _sigmoid(z: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * z))  # stable for large |z|


class LogisticRegression:
    def __init__(self, C: float = 1.0, max_iter: int = 50, tol: float = 1e-8) -> None:
        self.C = float(C)
        self.max_iter = max_iter
        self.tol = tol

    def fit(self, X: np.ndarray, y: np.ndarray) -> "LogisticRegression":
        X = np.asarray(X, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        self.mean_ = X.mean(axis=0)
        self.scale_ = X.std(axis=0)
        self.scale_[self.scale_ == 0] = 1.0
        Z = np.hstack([(X - self.mean_) / self.scale_, np.ones((len(X), 1))])
        w = np.zeros(Z.shape[1])
        penalty = np.eye(Z.shape[1]) / self.C
        penalty[-1, -1] = 0.0  # intercept
        for _ in range(self.max_iter):
            p = _sigmoid(Z @ w)
            grad = Z.T @ (p - y) + penalty @ w
            hess = (Z * (p * (1 - p))[:, None]).T @ Z + penalty + 1e-10 * np.eye(len(w))
            step = np.linalg.solve(hess, grad)
            w -= step
            if np.max(np.abs(step)) < self.tol:
                break
        self.coef_ = w
        return self

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        Z = (np.asarray(X, dtype=np.float64) - self.mean_) / self.scale_
        return _sigmoid(Z @ self.coef_[:-1] + self.coef_[-1])
