"""GCFF: exact expansion moves, visibility, units, presets, tuning, and the published-setting regression gates."""

import itertools
import math

import numpy as np
import pytest

from common.group_metric import TWO_THIRDS, score_frames
from common.scene import Frame, Person
from common.scene_io import read_frames
from services.grouper.baselines import gcff
from services.grouper.methods import make_method
from tests.conftest import dataset


def _energy(unary, labels, mdl):
    return unary[np.arange(len(labels)), labels].sum() + mdl * len(set(labels.tolist()))


@pytest.mark.parametrize("seed", range(6))
def test_expansion_move_is_the_best_expansion(seed):
    """The closed-form move equals brute force over every subset of people switching to alpha."""
    rng = np.random.default_rng(seed)
    n, k, mdl = 6, 4, float(rng.uniform(0.5, 3.0))
    unary = rng.uniform(0, 4, (n, k))
    labels = rng.integers(0, k, n)
    for alpha in range(k):
        move = gcff.expansion_move(unary, labels, alpha, mdl)
        assert set(np.flatnonzero(move != labels)) <= set(np.flatnonzero(labels != alpha))
        assert np.all((move == labels) | (move == alpha))
        best = min(
            _energy(unary, np.where(np.array(mask, bool), alpha, labels), mdl) for mask in itertools.product([0, 1], repeat=n)
        )
        assert _energy(unary, move, mdl) == pytest.approx(best)


def test_solver_never_increases_energy():
    rng = np.random.default_rng(7)
    unary = rng.uniform(0, 10, (12, 12))
    start = np.arange(12)
    out = gcff.expansion_solve(unary, start, mdl=5.0)
    assert _energy(unary, out, 5.0) <= _energy(unary, start, 5.0)


def test_visibility_penalises_the_person_behind():
    centre = np.array([[0.0, 0.0]])
    positions = np.array([[100.0, 0.0], [200.0, 0.0], [0.0, 100.0]])  # #1 stands right behind #0
    focal = np.zeros((3, 2))  # everybody votes for the centre, so all are in M_l
    cost = gcff.unary_costs(positions, focal, centre, mdl=1e6)
    assert cost[0, 0] == 0.0 and cost[2, 0] == 0.0  # cos(#0,#2) = 0: nobody hides anybody
    assert cost[1, 0] == pytest.approx(100.0**2)  # cos = 1, r1/r0 = 2


def _person(pid, x, y, theta_deg):
    return Person(pid, x, y, math.radians(theta_deg))


def test_metres_are_converted_to_centimetres():
    """A facing pair 1 m apart plus a far walker: one dyad at the Cocktail Party setting."""
    frame = Frame("f", (_person("a", 0, 0, 0), _person("b", 1.0, 0, 180), _person("c", 8.0, 8.0, 90)))
    est = make_method("gcff", preset="cocktail_party")
    assert est.setting() == (70.0, 30000.0)  # unfitted, the preset is the model
    assert [set(g) for g in est.predict(frame)] == [{"a", "b"}]
    # back to back, the o-space centres are 2.4 m apart: no group
    apart = Frame("g", (_person("a", 0, 0, 180), _person("b", 1.0, 0, 0)))
    assert est.predict(apart) == ()


def test_unknown_preset_and_model_id():
    with pytest.raises(ValueError, match="unknown gcff preset 'nope'"):
        make_method("gcff", preset="nope")
    est = make_method("gcff", stride_cm="55", mdl_cm2="9000", tune="false")
    assert est.stride_cm == 55.0 and est.tune is False
    assert est.model_id == "gcff(mdl_cm2=9000.0, stride_cm=55.0)" and est.sha256 == ""
    # a preset names the model it predicts with; the parameters keep what was given
    preset = make_method("gcff", preset="coffeebreak_seq2").fit([])
    assert preset.model_id == "gcff(mdl_cm2=7000.0, preset='coffeebreak_seq2', stride_cm=20.0)"
    assert (preset.stride_cm, preset.mdl_cm2) == (70.0, 30000.0)


def _score(frames, stride, mdl):
    est = make_method("gcff", stride_cm=stride, mdl_cm2=mdl, tune=False)
    preds = [est.predict(f) for f in frames]
    truths = [f.groups for f in frames]
    return score_frames(truths, preds, TWO_THIRDS).f1, score_frames(truths, preds, 1.0).f1


@pytest.mark.shared_data
def test_regression_cocktail_party():
    f1, f1_all = _score(read_frames(dataset("cocktail_party")), 70, 30000)
    assert f1 == pytest.approx(0.848, abs=0.02)
    assert f1_all == pytest.approx(0.640, abs=0.02)


@pytest.mark.shared_data
def test_regression_coffeebreak():
    frames = read_frames(dataset("coffeebreak"))
    seq1 = [f for f in frames if f.frame.startswith("seq1_")]
    seq2 = [f for f in frames if f.frame.startswith("seq2_")]
    assert len(seq1) == 45 and len(seq2) == 74
    assert _score(seq1, 50, 8000)[0] == pytest.approx(0.770, abs=0.02)
    assert _score(seq2, 20, 7000)[0] == pytest.approx(0.944, abs=0.02)


@pytest.mark.shared_data
def test_fit_tunes_on_validation_only():
    frames = read_frames(dataset("coffeebreak"))
    seq2 = [f for f in frames if f.frame.startswith("seq2_")]
    ungrouped_training = [f.with_groups(()) for f in seq2[:10]]  # training frames carry no usable signal
    est = make_method("gcff").fit(ungrouped_training, validation=seq2[::4])
    chosen = (est.stride_cm_, est.mdl_cm2_)
    assert (est.stride_cm, est.mdl_cm2) == (70.0, 30000.0)  # the parameters are not overwritten
    assert est.model_id == f"gcff(mdl_cm2={chosen[1]!r}, stride_cm={chosen[0]!r})"
    assert chosen in set(itertools.product(gcff.STRIDE_GRID_CM, gcff.MDL_GRID_CM2))
    assert _score(seq2[::4], *chosen)[0] >= _score(seq2[::4], 70, 30000)[0]
    assert _score(seq2[::4], *chosen)[0] > 0.9
    # a preset switches tuning off
    fixed = make_method("gcff", preset="coffeebreak_seq1").fit(ungrouped_training, validation=seq2[::4])
    assert (fixed.stride_cm_, fixed.mdl_cm2_) == (50.0, 8000.0)


def test_handles_empty_and_single_person_frames():
    est = make_method("gcff")
    assert est.predict(Frame("e", ())) == ()
    assert est.predict(Frame("s", (_person("a", 0, 0, 0),))) == ()


def test_scales_to_a_crowd_of_200():
    """200 people in random F-formations: GCFF still finds most groups (correctness at scale, not timing)."""
    from benchmarks.random_layouts import random_scene

    frames = [random_scene(np.random.default_rng(seed), 200) for seed in range(2)]
    est = make_method("gcff", preset="cocktail_party")
    score = score_frames([f.groups for f in frames], [est.predict(f) for f in frames], TWO_THIRDS)
    assert score.f1 > 0.8
