"""The input-smoothing study: causal per-person averages, validation-only choice, losses counted, ceiling labelled."""

import math

import pytest

from benchmarks.temporal_input_smoothing import RULES, ceilings, choose, losses, smooth_stream, smoothing_section
from common.scene import Frame, Person


def _frame(name, *people):
    return Frame(name, tuple(Person(pid, x, 0.0, theta) for pid, x, theta in people))


def test_smoothing_is_a_causal_average_per_person():
    stream = [
        _frame("s_1", ("a", 0.0, 0.0)),
        _frame("s_2", ("a", 1.0, math.pi / 2), ("b", 5.0, 1.0)),
        _frame("s_3", ("b", 7.0, 1.0)),
    ]
    out = smooth_stream(stream, position_memory=0.5, facing_memory=0.5)
    a1, a2 = out[0].people[0], out[1].people[0]
    assert (a1.x, a1.theta) == (0.0, 0.0)  # the first view is the measurement itself
    assert a2.x == pytest.approx(0.5)
    assert a2.theta == pytest.approx(math.pi / 4)  # facing averaged as a unit vector: halfway
    b2, b3 = out[1].people[1], out[2].people[0]
    assert (b2.x, b2.theta) == (5.0, 1.0)  # a person new to the stream starts from its own measurement
    assert b3.x == pytest.approx(6.0)
    assert [f.frame for f in out] == ["s_1", "s_2", "s_3"]
    # causal: the first two frames do not change when a later frame is appended or altered
    changed = smooth_stream(stream[:2] + [_frame("s_3", ("b", 100.0, -1.0))], 0.5, 0.5)
    assert changed[:2] == out[:2]


def test_memory_zero_leaves_the_stream_as_measured():
    stream = [_frame("s_1", ("a", 0.3, 0.2)), _frame("s_2", ("a", 0.9, -2.0))]
    out = smooth_stream(stream, 0.0, 0.0)
    assert [v for f in out for p in f.people for v in (p.x, p.theta)] == pytest.approx([0.3, 0.2, 0.9, -2.0])


def test_choice_uses_validation_only_and_ties_go_to_the_smaller_factors():
    validation = dict.fromkeys(RULES["joint"], (0.5, 0.4))
    assert choose(validation, RULES["joint"]) == (0.0, 0.0, 0.0)
    validation[(0.5, 0.3, 0.0)] = (0.9, 0.1)
    assert choose(validation, RULES["smoothing"]) == (0.5, 0.3, 0.0)
    assert choose(validation, RULES["switching"]) == (0.0, 0.0, 0.0)


def _data():
    joint = RULES["joint"]
    best = (0.5, 0.9, 0.98)
    tests = [dict.fromkeys(joint, (0.8, 0.6)) for _ in range(2)]
    tests[0][best], tests[1][best] = (0.84, 0.64), (0.86, 0.66)  # the best fixed candidate only on average
    tests[0][(0.0, 0.5, 0.0)] = (0.99, 0.9)  # best on one split alone, not on average
    tests[1][(0.0, 0.5, 0.0)] = (0.6, 0.4)

    def run(f23):
        rules = {q: {"chosen": [0.0, 0.0, 0.0], "test": [0.8, 0.6], "validation": 0.9} for q in RULES}
        rules["joint"] = {"chosen": list(best), "test": [f23, 0.5], "validation": 0.95}
        return rules

    mean = {q: [0.8, 0.6] for q in RULES}
    mean["joint"] = [0.8, 0.5]
    return {
        "rules": list(RULES),
        "settings": [{"setting": "x (folds5)", "runs": [run(0.7), run(0.9)], "mean": mean, "ceiling": ceilings(tests)}],
        "seconds": 42.0,
    }


def test_losses_name_setting_and_threshold():
    data = _data()
    assert losses(data, "joint") == ["x (folds5) @1"]
    assert losses(data, "switching") == []


def test_ceiling_is_one_candidate_for_every_split():
    data = _data()
    assert data["settings"][0]["ceiling"]["joint"] == pytest.approx([0.5, 0.9, 0.98, 0.85, 0.65])
    assert data["settings"][0]["ceiling"]["switching"] == pytest.approx([0.0, 0.0, 0.0, 0.8, 0.6])
    assert data["settings"][0]["ceiling"]["smoothing"] == pytest.approx([0.0, 0.0, 0.0, 0.8, 0.6])  # 0.795 on average


def test_section_renders_table_losses_and_command():
    text = smoothing_section(_data())
    assert "| x (folds5) | 0.800 / 0.600 | 0.800 / 0.600 | 0.800 / 0.600 | 0.800 / 0.500 |" in text
    assert "- `joint`: 1 of 2 (x (folds5) @1)" in text
    assert "0.850 / 0.650 at (0.5, 0.9, 0.98)" in text
    assert "--section temporal-input-smoothing   # 42 s" in text


def test_conclusions_are_worded_from_the_figures():
    data = _data()
    data["settings"][0]["setting"] = "cocktail_party (folds5)"
    text = smoothing_section(data)
    assert "No rule avoids every loss" not in text  # switching, smoothing and facing only lose nowhere here
    assert "Rules without a loss to the single frame: `switching`, `smoothing`" in text
    assert (
        "The largest loss of `joint`, which chooses among all candidates: cocktail_party (folds5) at T=1, 0.500 against 0.600."
        in text
    )
    assert "reaches 0.850 at T=2/3, short of DANTE's 0.883" in text
    for rule in RULES:
        data["settings"][0]["mean"][rule] = [0.7, 0.5]
    data["settings"][0]["mean"]["single"] = [0.8, 0.6]
    assert "No rule avoids every loss to the single frame." in smoothing_section(data)
