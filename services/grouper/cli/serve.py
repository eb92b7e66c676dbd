"""``python -m services.grouper [serve]``: run the grouper service.

Flags have environment overrides: ``--method`` (GROWL_METHOD), ``--model`` (GROWL_GROUPER_MODEL),
plus the shared ``--namespace/--robot/--connect/...`` (common/runtime/service_args.py).

``--robot`` also takes ``'*'`` (every robot in the namespace) or a comma list (``robot0,robot1``):
one grouper process then serves them all, with a queue, history and publisher per robot.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

from common.keys import DEFAULT_ROBOT, Keys, RobotSelection
from common.runtime.keyed_inbox import DEFAULT_MAX_KEYS
from common.runtime.service import setup_logging
from common.runtime.service_args import add_service_arguments
from common.runtime.zenoh_config import settings_from_args
from services.grouper.cli.common_args import parse_settings
from services.grouper.group_tracking import GroupTrackerParams
from services.grouper.methods import method_names

# Group tracks: a group is published once seen for CONFIRM_S, dissolves after DROPOUT_S unseen, and
# continues a track when its members overlap it by MIN_JACCARD (services/grouper/group_tracking.py).
DEFAULT_TRACKING = GroupTrackerParams()
# Temporal mode: off by default. On the demo's validation worlds (seeds 10-14, tracked people at
# 10 fps; `python -m benchmarks.tracking_replay score --motions none turn:20 --temporal
# --temporal-time-constant-s T`) it does not help: Setti F1@2/3 0.954 / 0.942-0.945 (still / turning
# robot) for T = 0.5, 2 and 8 s against 0.957 / 0.943 off; the trackers already hold the groups.
# On the datasets (docs/RESULTS.md "temporal-grouping", frames 3-5 s apart) GROWL gains from it.
# The time constant below is a starting point, not a measured choice.
DEFAULT_TEMPORAL = False
DEFAULT_TIME_CONSTANT_S = 2.0


def _env_float(name: str, default: float) -> float:
    raw = os.environ.get(name)
    if raw is None or raw == "":
        return default
    try:
        return float(raw)
    except ValueError:
        raise SystemExit(f"environment variable {name}: expected a number, got {raw!r}") from None


def _env_bool(name: str, default: bool) -> bool:
    raw = os.environ.get(name, "").strip().lower()
    if raw in ("1", "true", "yes", "on"):
        return True
    if raw in ("0", "false", "no", "off"):
        return False
    if raw:
        raise SystemExit(f"environment variable {name}: expected 1/0, true/false, yes/no or on/off, got {raw!r}")
    return default


def add_tracking_arguments(parser: argparse.ArgumentParser) -> None:
    """The group tracker's and the temporal mode's flags, with their environment overrides."""
    parser.add_argument(
        "--confirm-s",
        type=float,
        default=_env_float("GROWL_GROUP_CONFIRM_S", DEFAULT_TRACKING.confirm_s),
        help="seconds a group must be seen before it is published in 'groups' (env GROWL_GROUP_CONFIRM_S; "
        "default %(default)s; 0 = at once)",
    )
    parser.add_argument(
        "--dropout-s",
        type=float,
        default=_env_float("GROWL_GROUP_DROPOUT_S", DEFAULT_TRACKING.dropout_s),
        help="seconds a group may go unseen and keep its id (env GROWL_GROUP_DROPOUT_S; default %(default)s)",
    )
    parser.add_argument(
        "--min-jaccard",
        type=float,
        default=_env_float("GROWL_GROUP_MIN_JACCARD", DEFAULT_TRACKING.min_jaccard),
        help="least member overlap for a group to keep its id (env GROWL_GROUP_MIN_JACCARD; default %(default)s)",
    )
    parser.add_argument(
        "--max-member-speed-mps",
        type=float,
        default=_env_float("GROWL_GROUP_MAX_MEMBER_SPEED_MPS", DEFAULT_TRACKING.max_member_speed_mps),
        help="a person whose track moves faster than this (m/s) is in no group (env GROWL_GROUP_MAX_MEMBER_SPEED_MPS; "
        "default %(default)s; 0 = off)",
    )
    parser.add_argument(
        "--temporal",
        action=argparse.BooleanOptionalAction,
        default=_env_bool("GROWL_TEMPORAL", DEFAULT_TEMPORAL),
        help="group from pair scores filtered over the past frames of each robot's tracked people "
        "(env GROWL_TEMPORAL=1/0; default %(default)s)",
    )
    parser.add_argument(
        "--temporal-time-constant-s",
        type=float,
        default=_env_float("GROWL_TEMPORAL_TIME_CONSTANT_S", DEFAULT_TIME_CONSTANT_S),
        help="temporal mode: memory of the pair filter, seconds (memory per frame = exp(-dt / this); for "
        "GROWL's switching filter a pair switches with probability (1 - memory) / 2 per frame; "
        "env GROWL_TEMPORAL_TIME_CONSTANT_S; default %(default)s)",
    )


def step_options(args: argparse.Namespace) -> dict[str, Any]:
    """``GrouperStep`` keyword arguments from the flags; ``ValueError`` names a bad value."""
    tracking = GroupTrackerParams(
        min_jaccard=args.min_jaccard,
        confirm_s=args.confirm_s,
        dropout_s=args.dropout_s,
        max_time_jump_s=DEFAULT_TRACKING.max_time_jump_s,
        max_member_speed_mps=args.max_member_speed_mps,
    )
    tau = args.temporal_time_constant_s
    if args.temporal and not (tau > 0 and tau < float("inf")):
        raise ValueError(f"--temporal-time-constant-s: must be a finite number of seconds > 0, got {tau}")
    return {"tracking": tracking, "temporal_time_constant_s": tau if args.temporal else None}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from services.grouper.service import default_method

    parser.add_argument(
        "--method",
        default=os.environ.get("GROWL_METHOD", default_method()),
        choices=method_names(),
        help="grouping method (env GROWL_METHOD; default %(default)s)",
    )
    parser.add_argument(
        "--model",
        default=os.environ.get("GROWL_GROUPER_MODEL"),
        help="model file for learned methods (env GROWL_GROUPER_MODEL; default: the bundled one)",
    )
    parser.add_argument(
        "--set", dest="settings", action="append", default=[], metavar="KEY=VALUE", help="method parameter, repeatable"
    )
    parser.add_argument("--history", type=int, default=100, help="results kept for ?last=N queries (default %(default)s)")
    parser.add_argument(
        "--history-dir",
        type=Path,
        default=os.environ.get("GROWL_HISTORY_DIR") or None,
        help="folder where each robot's ?last=N history is kept across restarts (env GROWL_HISTORY_DIR, set by "
        "deploy/start.sh to its run folder; default: memory only)",
    )
    add_tracking_arguments(parser)
    parser.add_argument(
        "--max-robots",
        type=int,
        default=int(os.environ.get("GROWL_MAX_ROBOTS", DEFAULT_MAX_KEYS)),
        help="with --robot '*': most robots served; frames of further ones are rejected (env GROWL_MAX_ROBOTS; "
        "default %(default)s)",
    )
    add_service_arguments(parser)
    for action in parser._actions:
        if action.dest == "robot":  # GROWL_GROUPER_ROBOTS: the grouper's robots, GROWL_ROBOT staying one id for the rest
            action.default = os.environ.get("GROWL_GROUPER_ROBOTS") or action.default
            action.help = (
                "robot id, a comma list of ids, or '*' for every robot of the namespace: one grouper for many "
                "robots (env GROWL_GROUPER_ROBOTS, else GROWL_ROBOT; default %(default)s)"
            )


def robots_from_args(args: argparse.Namespace) -> tuple[Keys, RobotSelection]:
    """The namespace's keys and the robots to serve; ``SystemExit`` naming the flag when unusable."""
    try:
        selection = RobotSelection.parse(args.robot)
        if args.max_robots < 1:
            raise ValueError(f"--max-robots must be >= 1, got {args.max_robots}")
        if len(selection.robots) > args.max_robots:
            raise ValueError(f"{len(selection.robots)} robots listed, more than --max-robots {args.max_robots}")
        return Keys(args.namespace, selection.robots[0] if selection.robots else DEFAULT_ROBOT), selection
    except ValueError as exc:
        raise SystemExit(f"python -m services.grouper: --robot {args.robot!r}: {exc}") from None


def run(args: argparse.Namespace) -> int:
    setup_logging(args.log_level)
    from services.grouper.service import run_grouper

    keys, selection = robots_from_args(args)
    return run_grouper(
        keys,
        settings_from_args(args),
        args.method,
        parse_settings(args.settings),
        args.model,
        args.history,
        robots=selection,
        max_robots=args.max_robots,
        step_options=step_options(args),
        history_dir=args.history_dir,
    )
