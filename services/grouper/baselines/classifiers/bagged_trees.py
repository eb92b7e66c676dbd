"""Bagged classification trees (CART, Gini) in numpy.

Trees are grown level by level, all nodes of a level at once: features are quantised into at most
``n_bins`` quantile bins (thresholds are bin edges, as in histogram gradient boosting), so each
level costs a few ``bincount`` calls instead of a Python loop over nodes. Bagging draws a bootstrap
sample per tree (as sample weights) and averages the trees' leaf probabilities.
"""

from __future__ import annotations

import numpy as np


class Binner:
    """Quantile bins per feature, learned on training data."""

    def __init__(self, n_bins: int = 64) -> None:
        self.n_bins = n_bins

    def fit(self, X: np.ndarray) -> "Binner":
        qs = np.linspace(0, 1, self.n_bins + 1)[1:-1]
        self.edges_ = [np.unique(np.quantile(X[:, f], qs)) for f in range(X.shape[1])]
        return self

    def transform(self, X: np.ndarray) -> np.ndarray:
        """Bin index per value, (N, F) int64; value <= edge b goes to a bin <= b."""
        return np.stack([np.searchsorted(e, X[:, f], side="left") for f, e in enumerate(self.edges_)], axis=1)


class DecisionTree:
    """A CART tree on binned features. Internal node: go left iff bin <= ``threshold``."""

    def __init__(self, max_depth: int = 16, min_samples_leaf: int = 1) -> None:
        self.max_depth = max_depth
        self.min_samples_leaf = min_samples_leaf

    def fit_binned(self, B: np.ndarray, y: np.ndarray, weight: np.ndarray, n_bins: int) -> "DecisionTree":
        n, n_features = B.shape
        feature, threshold, left, right, value = [-1], [0], [-1], [-1], [0.0]
        pos_w = weight * y
        node = np.zeros(n, dtype=np.int64)  # global node id per sample, -1 once in a finished leaf
        node[weight == 0] = -1
        level = np.array([0])
        tot0 = weight.sum()
        value[0] = pos_w.sum() / tot0 if tot0 > 0 else 0.0
        for _depth in range(self.max_depth):
            active = node >= 0
            if not active.any() or level.size == 0:
                break
            local_of = np.full(len(feature), -1, dtype=np.int64)
            local_of[level] = np.arange(level.size)
            loc = local_of[node[active]]
            w_act, p_act = weight[active], pos_w[active]
            n_nodes = level.size
            tot = np.bincount(loc, weights=w_act, minlength=n_nodes)
            pos = np.bincount(loc, weights=p_act, minlength=n_nodes)
            parent_imp = 2.0 * pos * (tot - pos) / np.maximum(tot, 1e-12)
            best_imp = parent_imp - 1e-9
            best_f = np.full(n_nodes, -1)
            best_b = np.zeros(n_nodes, dtype=np.int64)
            for f in range(n_features):
                key = loc * n_bins + B[active, f]
                h_tot = np.bincount(key, weights=w_act, minlength=n_nodes * n_bins).reshape(n_nodes, n_bins)
                h_pos = np.bincount(key, weights=p_act, minlength=n_nodes * n_bins).reshape(n_nodes, n_bins)
                l_tot = np.cumsum(h_tot, axis=1)[:, :-1]
                l_pos = np.cumsum(h_pos, axis=1)[:, :-1]
                r_tot = tot[:, None] - l_tot
                r_pos = pos[:, None] - l_pos
                with np.errstate(divide="ignore", invalid="ignore"):
                    imp = 2.0 * l_pos * (l_tot - l_pos) / l_tot + 2.0 * r_pos * (r_tot - r_pos) / r_tot
                ok = (l_tot >= self.min_samples_leaf) & (r_tot >= self.min_samples_leaf)
                imp = np.where(ok, imp, np.inf)
                b = np.argmin(imp, axis=1)
                v = imp[np.arange(n_nodes), b]
                better = v < best_imp
                best_imp = np.where(better, v, best_imp)
                best_f = np.where(better, f, best_f)
                best_b = np.where(better, b, best_b)
            next_level = []
            child_of = np.full((len(feature), 2), -1, dtype=np.int64)
            for j, gid in enumerate(level):
                if best_f[j] < 0:
                    continue
                feature[gid], threshold[gid] = int(best_f[j]), int(best_b[j])
                for side in (0, 1):
                    feature.append(-1)
                    threshold.append(0)
                    left.append(-1)
                    right.append(-1)
                    value.append(0.0)
                    child_of[gid, side] = len(feature) - 1
                    next_level.append(len(feature) - 1)
                left[gid], right[gid] = int(child_of[gid, 0]), int(child_of[gid, 1])
            # route samples of split nodes to their children; others are finished
            act_idx = np.flatnonzero(active)
            cur = node[act_idx]
            feat_arr = np.array(feature)
            thr_arr = np.array(threshold)
            split = feat_arr[cur] >= 0
            go_left = B[act_idx, np.maximum(feat_arr[cur], 0)] <= thr_arr[cur]
            new_node = np.where(go_left, child_of[cur, 0], child_of[cur, 1])
            node[act_idx] = np.where(split, new_node, -1)
            level = np.array(next_level, dtype=np.int64)
            if level.size:
                routed = node >= 0
                c_tot = np.bincount(node[routed], weights=weight[routed], minlength=len(feature))
                c_pos = np.bincount(node[routed], weights=pos_w[routed], minlength=len(feature))
                for gid in level:
                    value[gid] = c_pos[gid] / c_tot[gid] if c_tot[gid] > 0 else 0.0
        self.feature_ = np.array(feature)
        self.threshold_ = np.array(threshold)
        self.left_ = np.array(left)
        self.right_ = np.array(right)
        self.value_ = np.array(value)
        return self

    def predict_binned(self, B: np.ndarray) -> np.ndarray:
        node = np.zeros(len(B), dtype=np.int64)
        rows = np.arange(len(B))
        for _ in range(self.max_depth + 1):
            f = self.feature_[node]
            internal = f >= 0
            if not internal.any():
                break
            go_left = B[rows, np.maximum(f, 0)] <= self.threshold_[node]
            node = np.where(internal, np.where(go_left, self.left_[node], self.right_[node]), node)
        return self.value_[node]


class BaggedTrees:
    def __init__(self, n_estimators: int = 10, max_depth: int = 16, n_bins: int = 64, seed: int = 0) -> None:
        self.n_estimators = int(n_estimators)
        self.max_depth = max_depth
        self.n_bins = n_bins
        self.seed = seed

    def fit(self, X: np.ndarray, y: np.ndarray) -> "BaggedTrees":
        X = np.asarray(X, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        self.binner_ = Binner(self.n_bins).fit(X)
        B = self.binner_.transform(X)
        rng = np.random.default_rng(self.seed)
        self.trees_ = []
        for _ in range(self.n_estimators):
            weight = np.bincount(rng.integers(0, len(X), len(X)), minlength=len(X)).astype(np.float64)
            self.trees_.append(DecisionTree(self.max_depth).fit_binned(B, y, weight, self.n_bins))
        return self

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        return self.predict_proba_grid(X, [self.n_estimators])[self.n_estimators]

    def predict_proba_grid(self, X: np.ndarray, counts: list[int]) -> dict[int, np.ndarray]:
        """Probabilities using the first m trees, for each m in ``counts`` (bagging is prefix-consistent)."""
        B = self.binner_.transform(np.asarray(X, dtype=np.float64))
        cum = np.zeros(len(B))
        out = {}
        wanted = set(counts)
        for m, tree in enumerate(self.trees_, start=1):
            cum += tree.predict_binned(B)
            if m in wanted:
                out[m] = cum / m
        return out
