"""The registry of grouping methods by name (``--method NAME``).

Imports are lazy so that ``--method gcff`` does not pay for importing torch.
"""

from __future__ import annotations

import importlib
from typing import Any

from services.grouper.estimator import GroupEstimator

# name -> "module:Class"
METHODS: dict[str, str] = {
    "gcff": "services.grouper.baselines.gcff:GCFF",
    "reform": "services.grouper.baselines.reform:REFORM",
    "proximity": "services.grouper.baselines.proximity:Proximity",
    "one-group": "services.grouper.baselines.one_group:OneGroup",
    "growl": "services.grouper.growl.estimator:GROWL",
    "growl-paper": "services.grouper.growl.estimator:GROWLPaper",
}


def method_names() -> list[str]:
    return sorted(METHODS)


def method_class(name: str) -> type[GroupEstimator]:
    """The estimator class registered as ``name``; ``ValueError`` names an unknown method."""
    if name not in METHODS:
        raise ValueError(f"unknown method '{name}' (known: {', '.join(method_names())})")
    module_name, class_name = METHODS[name].split(":")
    cls: type[GroupEstimator] = getattr(importlib.import_module(module_name), class_name)
    return cls


def make_method(name: str, **params: Any) -> GroupEstimator:
    """Build a method by name from parameters that may be command-line strings (``--set k=v``).

    ``ValueError`` names the unknown method, the unknown parameter or the unusable value.
    """
    cls = method_class(name)
    estimator = cls(**cls.coerce_params(params))
    estimator.check_params()
    return estimator
