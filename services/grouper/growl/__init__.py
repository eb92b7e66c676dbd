"""GROWL: leakage-free GraphSAGE link prediction for conversational groups.

features (what the network sees) -> model (GraphSAGE-mean encoder + pair decoder) -> grouping (links to
groups); training fits a model; config names the ``paper`` and ``best`` configurations; estimator puts it
behind the ``GroupEstimator`` interface.
"""
