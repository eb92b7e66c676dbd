"""The grouper service's group-tracking and temporal flags, their environment overrides and checks."""

import argparse

import pytest

from services.grouper.cli import serve


def parse(argv, monkeypatch, **env):
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    parser = argparse.ArgumentParser()
    serve.add_arguments(parser)
    return parser.parse_args(argv)


def test_defaults_are_the_documented_ones(monkeypatch):
    for k in ("GROWL_GROUP_CONFIRM_S", "GROWL_GROUP_DROPOUT_S", "GROWL_GROUP_MIN_JACCARD", "GROWL_TEMPORAL"):
        monkeypatch.delenv(k, raising=False)
    opts = serve.step_options(parse([], monkeypatch))
    assert opts["tracking"] == serve.DEFAULT_TRACKING
    assert opts["temporal_time_constant_s"] is (serve.DEFAULT_TIME_CONSTANT_S if serve.DEFAULT_TEMPORAL else None)


def test_flags_and_environment_overrides(monkeypatch):
    args = parse([], monkeypatch, GROWL_GROUP_CONFIRM_S="0.3", GROWL_GROUP_DROPOUT_S="2", GROWL_TEMPORAL="1")
    opts = serve.step_options(args)
    assert opts["tracking"].confirm_s == 0.3 and opts["tracking"].dropout_s == 2.0
    assert opts["temporal_time_constant_s"] == serve.DEFAULT_TIME_CONSTANT_S
    opts = serve.step_options(parse(["--confirm-s", "0", "--no-temporal", "--min-jaccard", "0.7"], monkeypatch))
    assert opts["tracking"].confirm_s == 0.0 and opts["tracking"].min_jaccard == 0.7
    assert opts["temporal_time_constant_s"] is None


def test_bad_values_name_the_flag_or_variable(monkeypatch):
    with pytest.raises(SystemExit, match="GROWL_GROUP_CONFIRM_S: expected a number"):
        parse([], monkeypatch, GROWL_GROUP_CONFIRM_S="soon")
    monkeypatch.delenv("GROWL_GROUP_CONFIRM_S")
    with pytest.raises(SystemExit, match="GROWL_TEMPORAL: expected 1/0"):
        parse([], monkeypatch, GROWL_TEMPORAL="maybe")
    monkeypatch.delenv("GROWL_TEMPORAL")
    with pytest.raises(ValueError, match="confirm_s: must be a finite number >= 0"):
        serve.step_options(parse(["--confirm-s", "-1"], monkeypatch))
    with pytest.raises(ValueError, match="--temporal-time-constant-s: must be"):
        serve.step_options(parse(["--temporal", "--temporal-time-constant-s", "0"], monkeypatch))
