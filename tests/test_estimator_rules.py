"""The rules every grouping estimator follows (services/grouper/estimator.py)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError

from common.scene_io import read_frames
from services.grouper.baselines.reform import REFORM
from services.grouper.methods import make_method, method_names
from tests.conftest import dataset


def _frames(name: str, count: int) -> list:
    return read_frames(dataset(name))[:count]


def _same_probabilities(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return a.shape == b.shape and np.array_equal(a, b)


@pytest.mark.shared_data
@pytest.mark.parametrize("name", ["proximity", "one-group", "growl", "reform", "gcff"])
def test_predict_with_probabilities_equals_predict_and_pair_probabilities(name: str) -> None:
    est = make_method(name)
    if name == "reform":
        est.fit(_frames("cocktail_party", 60))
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
    _, probs = est.predict_with_probabilities(frame)
    assert len(calls) == 1
    assert probs is not None and probs.shape == (len(frame), len(frame))
    calls.clear()
    est.predict(frame)
    est.pair_probabilities(frame)
    assert len(calls) == 2  # the counter sees every pass, so the single pass above is real


# -- scikit-learn's rules, for every registered method -----------------------------------------
# Parameters that keep each method's fit small enough for a unit test; they are part of what the
# rules are checked with (get_params() must still equal them after fit).
FAST_PARAMS: dict[str, dict[str, Any]] = {
    "growl": {"config": "best-single", "epochs": 1, "max_steps": 4},
    "growl-paper": {"epochs": 1, "max_steps": 4},
}


def _data() -> tuple[tuple[list, list], tuple[list, list], list]:
    """Two different training sets (frames, validation) and test frames."""
    cocktail = read_frames(dataset("cocktail_party"))
    coffee = read_frames(dataset("coffeebreak"))
    return (cocktail[:30], cocktail[30:45]), (coffee[:30], coffee[30:45]), cocktail[200:204] + coffee[100:104]


def _outputs(est: Any, frames: list) -> list[tuple[Any, Any]]:
    return [(est.predict(f), est.pair_probabilities(f)) for f in frames]


def _same_outputs(a: list[tuple[Any, Any]], b: list[tuple[Any, Any]]) -> bool:
    return all(ga == gb and _same_probabilities(pa, pb) for (ga, pa), (gb, pb) in zip(a, b, strict=True))


@pytest.mark.shared_data
@pytest.mark.parametrize("name", method_names())
def test_fit_keeps_params_refits_from_scratch_and_clones(name: str) -> None:
    first, second, test = _data()
    est = make_method(name, **FAST_PARAMS.get(name, {}))
    given = est.get_params()
    est.fit(*first)
    assert est.get_params() == given  # fit never writes a parameter
    est.fit(*second)
    assert est.get_params() == given
    fresh = make_method(name, **FAST_PARAMS.get(name, {})).fit(*second)
    assert _same_outputs(_outputs(est, test), _outputs(fresh, test))  # nothing of the first fit is left
    assert est.fitted_attributes() == fresh.fitted_attributes()
    assert getattr(est, "model_id", None) == getattr(fresh, "model_id", None)
    copy = clone(est)
    assert type(copy) is type(est) and copy.get_params() == given
    assert not [k for k in vars(copy) if k.endswith("_") and not k.startswith("_")]  # unfitted


@pytest.mark.shared_data
@pytest.mark.parametrize("name", method_names())
def test_fitted_attributes_end_in_an_underscore(name: str) -> None:
    first, _, _ = _data()
    est = make_method(name, **FAST_PARAMS.get(name, {}))
    before = set(vars(est))
    assert before == set(est.get_params())  # an unfitted estimator holds its parameters only
    est.fit(*first)
    learnt = set(vars(est)) - before
    assert all(k.endswith("_") for k in learnt), sorted(learnt)
    if name != "one-group":  # the one method with nothing to learn
        assert learnt


@pytest.mark.shared_data
def test_methods_that_must_learn_refuse_to_predict_unfitted() -> None:
    frame = _frames("cocktail_party", 1)[0]
    for name in ("reform", "growl-paper"):
        with pytest.raises(NotFittedError, match="fit"):
            make_method(name).predict(frame)
    # a complete setting in the parameters is a model: GCFF and proximity predict with it unfitted
    assert make_method("gcff", preset="cocktail_party").predict(frame) == make_method(
        "gcff", stride_cm=70.0, mdl_cm2=30000.0, tune=False
    ).fit([]).predict(frame)
    assert make_method("proximity", distance_m=1.2).predict(frame) == make_method("proximity", distance_m=1.2, tune=False).fit(
        []
    ).predict(frame)


def test_command_line_strings_are_coerced_and_bad_names_named() -> None:
    est = make_method("reform", C="0.5", k="3", tune="false", classifier="knn")
    assert est.get_params() == {**REFORM().get_params(), "C": 0.5, "k": 3, "tune": False, "classifier": "knn"}
    est.set_params(n_estimators="11")
    assert est.n_estimators == 11
    with pytest.raises(ValueError, match="method 'gcff' has no parameter 'nope' \\(known: mdl_cm2, preset, stride_cm, tune\\)"):
        make_method("gcff", nope=1)
    with pytest.raises(ValueError, match="parameter 'k' expects int, got 'three'"):
        make_method("reform", k="three")
    with pytest.raises(ValueError, match="unknown GROWL configuration 'nope'"):
        make_method("growl", config="nope")


def test_growl_paper_defaults_to_the_paper_configuration() -> None:
    assert make_method("growl-paper").get_params()["config"] == "paper"
    assert clone(make_method("growl-paper")).config == "paper"
