"""The rules every grouping estimator follows (services/grouper/estimator.py)."""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
import pytest

from common.scene_io import read_frames
from services.grouper.methods import make_method
from tests.conftest import dataset


def _frames(name: str, count: int) -> list:
    return read_frames(dataset(name))[:count]


def _same_probabilities(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return a.shape == b.shape and np.array_equal(a, b)


@pytest.mark.shared_data
@pytest.mark.parametrize("name", ["proximity", "one-group", "growl"])
def test_predict_with_probabilities_equals_predict_and_pair_probabilities(name: str) -> None:
    est = make_method(name)
    frames = _frames("salsa_ps", 3) + _frames("cocktail_party", 2)
    for frame in frames:
        groups, probs = est.predict_with_probabilities(frame)
        assert groups == est.predict(frame)
        assert _same_probabilities(probs, est.pair_probabilities(frame))


def _counting(calls: list[int], fn: Callable[..., Any]) -> Callable[..., Any]:
    def wrapped(*args: Any, **kwargs: Any) -> Any:
        calls.append(1)
        return fn(*args, **kwargs)

    return wrapped


@pytest.mark.shared_data
def test_growl_runs_its_network_once_per_predict_with_probabilities(monkeypatch: pytest.MonkeyPatch) -> None:
    est = make_method("growl")
    frame = _frames("salsa_ps", 1)[0]
    est.predict(frame)  # load the model
    net = est.network_
    calls: list[int] = []
    # the dense pass calls net(...) -> forward, the sparse pass forward_pairs: count both
    monkeypatch.setattr(net, "forward", _counting(calls, net.forward))
    monkeypatch.setattr(net, "forward_pairs", _counting(calls, net.forward_pairs))
    groups, probs = est.predict_with_probabilities(frame)
    assert len(calls) == 1
    assert probs is not None and probs.shape == (len(frame), len(frame))
    calls.clear()
    est.predict(frame)
    est.pair_probabilities(frame)
    assert len(calls) == 2  # the counter sees every pass, so the single pass above is real
