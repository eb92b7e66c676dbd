"""Small binary classifiers in numpy (no scikit-learn) for REFORM's pair classification.

Each has ``fit(X, y)`` with X (N, F) float features and y (N,) 0/1 labels, and
``predict_proba(X) -> (M,)`` the probability of label 1. Where a hyperparameter grid can be scored
from one fitted model (KNN's k, the number of bagged trees) a ``*_grid`` method returns the
probabilities for every grid value at once.
"""

from services.grouper.baselines.classifiers.bagged_trees import BaggedTrees, DecisionTree
from services.grouper.baselines.classifiers.knn import WeightedKNN
from services.grouper.baselines.classifiers.logistic import LogisticRegression

__all__ = ["BaggedTrees", "DecisionTree", "LogisticRegression", "WeightedKNN"]
