"""Arguments shared by the grouper's ``evaluate`` and ``predict`` commands."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from common.cli import UserError
from common.scene import Frame
from common.scene_io import read_frames
from services.grouper.methods import method_names


def add_method_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--method", required=True, help=f"grouping method ({', '.join(method_names())})")
    parser.add_argument(
        "--set",
        dest="settings",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="method parameter, repeatable (e.g. --set stride_cm=70 --set tune=false)",
    )
    parser.add_argument(
        "--orientation",
        choices=("head", "body"),
        default="head",
        help="which facing direction the method sees: 'head' (theta) or 'body' (theta_body, SALSA)",
    )


def parse_settings(settings: Sequence[str]) -> dict[str, Any]:
    """``["a=1", "b=x"]`` -> ``{"a": "1", "b": "x"}``; types are coerced by the method."""
    out: dict[str, Any] = {}
    for item in settings:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise UserError(f"--set expects KEY=VALUE, got {item!r}")
        out[key] = value.strip()
    return out


def read_many(paths: Sequence[str], orientation: str) -> list[Frame]:
    frames: list[Frame] = []
    for path in paths:
        frames.extend(read_frames(Path(path), orientation=orientation))
    return frames
