"""Auxiliary training data: other datasets join each split's training part, never its evaluation."""

from __future__ import annotations

import subprocess
import sys

import pytest

from common.scene import Frame, Person
from common.scene_io import read_frames
from services.grouper.evaluation import evaluate
from services.grouper.protocols import CopyFinder, folds5_splits, with_auxiliary_training
from tests.conftest import dataset


def _frame(name: str, points: list[tuple[float, float]]) -> Frame:
    return Frame(name, tuple(Person(f"p{k}", x, y, 0.0) for k, (x, y) in enumerate(points)))


def test_auxiliary_frames_join_training_only_and_target_frames_repeat() -> None:
    target = [_frame(f"t{k}", [(k, 0.0), (k, 1.0), (k, 2.0)]) for k in range(10)]
    aux = [_frame(f"a{k}", [(100.0 + k, 0.0), (100.0 + k, 1.0), (100.0 + k, 2.0)]) for k in range(4)]
    plain = folds5_splits(target)
    mixed = with_auxiliary_training(plain, aux, repeat=3)
    for p, m in zip(plain, mixed):
        assert m.validation == p.validation and m.test == p.test
        assert m.train == p.train * 3 + aux


def test_a_twin_of_the_evaluated_frames_is_refused() -> None:
    target = [_frame(f"t{k}", [(k, 0.0), (k, 1.0), (k, 2.0)]) for k in range(10)]
    # the same people 4 cm away, other ids, one more person: a re-transcription of frame t7
    twin = Frame(
        "copy", tuple(Person(f"q{k}", x + 0.04, y, 1.0) for k, (x, y) in enumerate([(7, 0.0), (7, 1.0), (7, 2.0), (9, 9)]))
    )
    with pytest.raises(ValueError, match=r"copy of .* frame 't7'"):
        with_auxiliary_training(folds5_splits(target), [twin])
    far = Frame("far", tuple(Person(f"q{k}", x + 0.5, y, 1.0) for k, (x, y) in enumerate([(7, 0.0), (7, 1.0), (7, 2.0)])))
    assert len(with_auxiliary_training(folds5_splits(target), [far])[0].train) == len(folds5_splits(target)[0].train) + 1


@pytest.mark.shared_data
def test_cocktail_party_and_its_dante_copy_are_recognised_as_twins() -> None:
    cp = read_frames(dataset("cocktail_party"))
    finder = CopyFinder(read_frames(dataset("cocktail_party_dante")))
    assert sum(finder.is_copy(f) for f in cp) >= 300
    assert not any(CopyFinder(read_frames(dataset("coffeebreak"))).is_copy(f) for f in cp[:40])


@pytest.mark.shared_data
def test_evaluate_trains_on_the_auxiliary_frames() -> None:
    frames = read_frames(dataset("coffeebreak"))
    aux = read_frames(dataset("cocktail_party"))[:50]
    result = evaluate("proximity", frames, "folds5", auxiliary=aux, repeat=2)
    assert result["n_auxiliary_frames"] == 50 and result["repeat"] == 2
    plain = folds5_splits(frames)
    assert [r["n_train"] for r in result["runs"]] == [2 * len(s.train) + 50 for s in plain]


@pytest.mark.shared_data
def test_cli_refuses_the_evaluated_dataset_as_auxiliary() -> None:
    path = str(dataset("coffeebreak"))
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "services.grouper",
            "evaluate",
            "--method",
            "proximity",
            "--data",
            path,
            "--protocol",
            "folds5",
            "--auxiliary",
            path,
        ],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 2
    assert "auxiliary training data contains a copy" in out.stderr
