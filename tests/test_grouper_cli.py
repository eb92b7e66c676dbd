"""The grouper's ``evaluate`` and ``predict`` commands: results, output files and one-line user errors."""

import json

import pytest

from common.cli import dispatch
from common.group_metric import score_frames
from common.scene_io import read_frames
from services.grouper.__main__ import COMMANDS

PROG = "python -m services.grouper"


def _cli(argv, capsys):
    try:
        code = dispatch(PROG, COMMANDS, default="serve", argv=argv)
    except SystemExit as exc:  # argparse errors exit from inside the parser
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def _frame(name, offset, with_body=True):
    """Two well-separated facing dyads and one far singleton."""
    people = [
        {"id": "a", "x": offset + 0.0, "y": 0.0, "theta": 0.0},
        {"id": "b", "x": offset + 0.8, "y": 0.0, "theta": 3.1},
        {"id": "c", "x": offset + 0.0, "y": 5.0, "theta": 1.5},
        {"id": "d", "x": offset + 0.0, "y": 5.7, "theta": -1.5},
        {"id": "e", "x": offset + 9.0, "y": 9.0, "theta": 0.3},
    ]
    if with_body:
        for p in people:
            p["theta_body"] = p["theta"] + 0.1
    return {"frame": name, "people": people, "groups": [["a", "b"], ["c", "d"]]}


@pytest.fixture
def scene(tmp_path):
    path = tmp_path / "scene.jsonl"
    path.write_text("".join(json.dumps(_frame(f"f{k}", 0.01 * k)) + "\n" for k in range(20)))
    return path


def test_evaluate_prints_table_with_both_thresholds(scene, capsys):
    code, out, _ = _cli(["evaluate", "--method", "proximity", "--data", str(scene), "--protocol", "folds5"], capsys)
    assert code == 0
    assert "T=2/3" in out and "T=1" in out and "runs 5" in out
    # proximity with any tuned distance in (0.8, 4.0) m solves this scene exactly
    row = next(line for line in out.splitlines() if line.startswith("T=2/3"))
    assert row.split()[-3:] == ["1.000", "±", "0.000"]


def test_evaluate_json_and_paper_is_labelled_leaky(scene, capsys):
    code, out, _ = _cli(
        ["evaluate", "--method", "one-group", "--data", str(scene), "--protocol", "paper", "--seeds", "3", "--json"],
        capsys,
    )
    assert code == 0
    result = json.loads(out)
    assert result["leaky"] is True and "leaky" in result["note"]
    assert result["summary"]["runs"] == 3
    # one group of five vs two dyads: no dyad reaches 2/3 of max(2, 5)
    assert result["summary"]["T=2/3"]["f1"]["mean"] == 0.0
    code, out, _ = _cli(
        ["evaluate", "--method", "one-group", "--data", str(scene), "--protocol", "paper", "--seeds", "2"], capsys
    )
    assert "TEMPORALLY LEAKY" in out


def test_evaluate_cross_needs_train(scene, capsys):
    code, _, err = _cli(["evaluate", "--method", "proximity", "--data", str(scene), "--protocol", "cross"], capsys)
    assert code == 2 and "needs --train" in err and "Traceback" not in err
    code, out, _ = _cli(
        [
            "evaluate",
            "--method",
            "proximity",
            "--data",
            str(scene),
            "--train",
            str(scene),
            "--protocol",
            "cross",
            "--orientation",
            "body",
        ],
        capsys,
    )
    assert code == 0 and "cross" in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--method", "nope", "--data", "SCENE", "--protocol", "temporal"], "unknown method 'nope'"),
        (["--method", "proximity", "--data", "MISSING", "--protocol", "temporal"], "no such file"),
        (["--method", "proximity", "--data", "BAD", "--protocol", "temporal"], "bad.jsonl:2: bad JSON"),
        (["--method", "proximity", "--data", "SCENE", "--protocol", "temporal", "--set", "foo=1"], "no parameter 'foo'"),
        (["--method", "proximity", "--data", "SCENE", "--protocol", "temporal", "--set", "foo"], "expects KEY=VALUE"),
        (
            ["--method", "proximity", "--data", "SCENE", "--protocol", "temporal", "--set", "distance_m=far"],
            "parameter 'distance_m' expects float",
        ),
        (["--method", "proximity", "--data", "SCENE", "--protocol", "nope"], "invalid choice"),
    ],
)
def test_evaluate_user_errors_are_one_line(scene, tmp_path, capsys, argv, message):
    bad = tmp_path / "bad.jsonl"
    bad.write_text(json.dumps(_frame("x", 0)) + "\n{not json\n")
    subst = {"SCENE": str(scene), "MISSING": str(tmp_path / "missing.jsonl"), "BAD": str(bad)}
    code, _out, err = _cli(["evaluate"] + [subst.get(a, a) for a in argv], capsys)
    assert code == 2
    assert message in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_predict_round_trips_and_scores(scene, tmp_path, capsys):
    out_path = tmp_path / "out.jsonl"
    code, out, _ = _cli(
        ["predict", "--method", "proximity", "--set", "distance_m=1.2", "--data", str(scene), "--out", str(out_path)],
        capsys,
    )
    assert code == 0 and "wrote 20 frames" in out
    truth = read_frames(scene)
    predicted = read_frames(out_path)
    assert [f.people for f in predicted] == [f.people for f in truth]  # people (incl. theta_body) untouched
    assert score_frames([f.groups for f in truth], [f.groups for f in predicted], 1.0).f1 == 1.0
    # a distance below the dyads' spacing predicts nothing: groups are really replaced
    _cli(["predict", "--method", "proximity", "--set", "distance_m=0.5", "--data", str(scene), "--out", str(out_path)], capsys)
    assert all(f.groups == () for f in read_frames(out_path))


def test_predict_with_train_tunes_first(scene, tmp_path, capsys):
    out_path = tmp_path / "out.jsonl"
    code, _out, _ = _cli(
        [
            "predict",
            "--method",
            "proximity",
            "--set",
            "distance_m=0.3",
            "--train",
            str(scene),
            "--data",
            str(scene),
            "--out",
            str(out_path),
        ],
        capsys,
    )
    assert code == 0
    predicted = read_frames(out_path)
    assert score_frames([f.groups for f in read_frames(scene)], [f.groups for f in predicted], 1.0).f1 == 1.0


def test_predict_user_errors(scene, tmp_path, capsys):
    out_path = tmp_path / "out.jsonl"
    code, _, err = _cli(
        ["predict", "--method", "proximity", "--model", "m.pt", "--data", str(scene), "--out", str(out_path)], capsys
    )
    assert code == 2 and "model" in err and "Traceback" not in err
    code, _, err = _cli(
        ["predict", "--method", "proximity", "--data", str(tmp_path / "none.jsonl"), "--out", str(out_path)], capsys
    )
    assert code == 2 and "no such file" in err
    assert not out_path.exists()
    code, _, err = _cli(["predict", "--method", "proximity", "--data", str(scene), "--out", str(tmp_path)], capsys)
    assert code == 2 and "cannot write" in err and "Traceback" not in err
    no_body = tmp_path / "nobody.jsonl"
    no_body.write_text(json.dumps(_frame("x", 0, with_body=False)) + "\n")
    code, _, err = _cli(
        ["predict", "--method", "proximity", "--orientation", "body", "--data", str(no_body), "--out", str(out_path)], capsys
    )
    assert code == 2 and "nobody.jsonl" in err and "no theta_body" in err


def test_predict_reform_needs_training(scene, tmp_path, capsys):
    out_path = tmp_path / "out.jsonl"
    code, _, err = _cli(["predict", "--method", "reform", "--data", str(scene), "--out", str(out_path)], capsys)
    assert code == 2 and "not fitted" in err and "Traceback" not in err
    code, _, _ = _cli(
        ["predict", "--method", "reform", "--train", str(scene), "--data", str(scene), "--out", str(out_path)], capsys
    )
    assert code == 0
    truth = read_frames(scene)
    assert score_frames([f.groups for f in truth], [f.groups for f in read_frames(out_path)], 1.0).f1 == 1.0


def test_evaluate_gcff_preset(scene, capsys):
    code, out, _ = _cli(
        [
            "evaluate",
            "--method",
            "gcff",
            "--set",
            "preset=cocktail_party",
            "--data",
            str(scene),
            "--protocol",
            "temporal",
            "--json",
        ],
        capsys,
    )
    assert code == 0
    run = json.loads(out)["runs"][0]
    assert run["fitted"]["stride_cm_"] == 70.0 and run["params"]["preset"] == "cocktail_party"
    assert run["model_id"] == "gcff(mdl_cm2=30000.0, preset='cocktail_party', stride_cm=70.0)"


def test_evaluate_repeats_seeded_methods(scene, capsys):
    code, out, _ = _cli(
        ["evaluate", "--method", "reform", "--data", str(scene), "--protocol", "temporal", "--seeds", "2", "--json"], capsys
    )
    assert code == 0
    result = json.loads(out)
    assert [r["seed"] for r in result["runs"]] == [0, 1] and result["summary"]["runs"] == 2
    code, _, err = _cli(
        ["evaluate", "--method", "proximity", "--data", str(scene), "--protocol", "temporal", "--seeds", "0"], capsys
    )
    assert code == 2 and "--seeds must be >= 1" in err


def test_real_command_line_exit_codes(scene, tmp_path):
    """Through ``python -m`` as a user runs it: status 0 with a table, status 2 with one line and no traceback."""
    import subprocess
    import sys

    ok = subprocess.run(
        [
            sys.executable,
            "-m",
            "services.grouper",
            "evaluate",
            "--method",
            "one-group",
            "--data",
            str(scene),
            "--protocol",
            "temporal",
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert ok.returncode == 0 and "T=2/3" in ok.stdout
    bad = subprocess.run(
        [
            sys.executable,
            "-m",
            "services.grouper",
            "predict",
            "--method",
            "gcff",
            "--set",
            "stride_cm=wide",
            "--data",
            str(scene),
            "--out",
            str(tmp_path / "o.jsonl"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode == 2
    assert bad.stderr.strip() == "python -m services.grouper predict: error: parameter 'stride_cm' expects float, got 'wide'"


def test_evaluate_temporal_prints_both_modes(scene, capsys):
    code, out, err = _cli(
        ["evaluate", "--method", "proximity", "--data", str(scene), "--protocol", "temporal", "--temporal"], capsys
    )
    assert code == 0, err
    assert "temporal mode, exponential filter, same models (memory chosen on validation per run:" in out
    assert "temporal minus single-frame F1 (95 % paired block bootstrap interval over the test frames): T=2/3 " in out
    code, out, _ = _cli(
        ["evaluate", "--method", "proximity", "--data", str(scene), "--protocol", "temporal", "--temporal", "--json"], capsys
    )
    result = json.loads(out)
    assert result["temporal"] and "memory" in result["runs"][0]["temporal"]
    assert result["temporal_summary"]["T=2/3"]["f1"]["mean"] == pytest.approx(
        result["runs"][0]["temporal"]["scores"]["T=2/3"]["f1"]
    )
    diff = result["temporal_difference"]["T=2/3"]
    assert diff["difference"] == pytest.approx(
        result["temporal_summary"]["T=2/3"]["f1"]["mean"] - result["summary"]["T=2/3"]["f1"]["mean"]
    )
    assert diff["low"] <= diff["difference"] <= diff["high"]


def test_predict_temporal_streams_and_memory_errors(scene, tmp_path, capsys):
    out_path = tmp_path / "out.jsonl"
    argv = ["predict", "--method", "proximity", "--set", "distance_m=1.2", "--data", str(scene), "--out", str(out_path)]
    code, out, err = _cli([*argv, "--temporal", "--memory", "0.5"], capsys)
    assert code == 0, err
    assert "temporal, exponential filter, memory 0.5" in out
    assert score_frames([f.groups for f in read_frames(scene)], [f.groups for f in read_frames(out_path)]).f1 == 1.0
    code, _, err = _cli([*argv, "--memory", "0.5"], capsys)
    assert code != 0 and "--memory is used only with --temporal" in err
    code, _, err = _cli([*argv, "--temporal", "--memory", "1.5"], capsys)
    assert code != 0 and "--memory: must be in [0, 1)" in err
    code, _, err = _cli([*argv, "--filter", "exponential"], capsys)
    assert code != 0 and "--filter is used only with --temporal" in err
    code, _, err = _cli([*argv, "--temporal", "--filter", "switching"], capsys)  # proximity has no probabilities
    assert code != 0 and "--filter: temporal filter 'switching' needs link probabilities" in err
