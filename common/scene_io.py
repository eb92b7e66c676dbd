"""Read and write scenes as JSON lines, the format of the research datasets in ``../shared/datasets``.

One JSON object per line::

    {"frame": "<id>", "people": [{"id": "<pid>", "x": float, "y": float, "theta": float,
                                  "theta_body": float?, "valid": bool?}, ...],
     "groups": [["<pid>", "<pid>", ...], ...]}

Every problem is reported as a ``SceneFormatError`` naming the file, the line and what is wrong.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from common.scene import Frame, Person


class SceneFormatError(ValueError):
    """A scene file or record that does not follow the format; the message says where and why."""


def _where(source: str, line_no: int | None) -> str:
    return f"{source}:{line_no}" if line_no is not None else source


def _number(value: Any, key: str, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SceneFormatError(f"{where}: '{key}' must be a number, got {type(value).__name__}")
    if not math.isfinite(value):
        raise SceneFormatError(f"{where}: '{key}' is not finite ({value})")
    return float(value)


def frame_from_dict(obj: Any, source: str = "<record>", line_no: int | None = None) -> Frame:
    """Validate one decoded record and build a ``Frame``."""
    where = _where(source, line_no)
    if not isinstance(obj, dict):
        raise SceneFormatError(f"{where}: a frame must be a JSON object, got {type(obj).__name__}")
    for key in ("frame", "people"):
        if key not in obj:
            raise SceneFormatError(f"{where}: missing key '{key}'")
    frame_id = str(obj["frame"])
    where = f"{where} (frame {frame_id})"
    if not isinstance(obj["people"], list):
        raise SceneFormatError(f"{where}: 'people' must be a list")
    people: list[Person] = []
    seen: set[str] = set()
    for k, p in enumerate(obj["people"]):
        pwhere = f"{where} person #{k}"
        if not isinstance(p, dict):
            raise SceneFormatError(f"{pwhere}: must be an object")
        for key in ("id", "x", "y", "theta"):
            if key not in p:
                raise SceneFormatError(f"{pwhere}: missing key '{key}'")
        pid = str(p["id"])
        if pid in seen:
            raise SceneFormatError(f"{where}: duplicate person id '{pid}'")
        seen.add(pid)
        theta_body = p.get("theta_body")
        valid = p.get("valid")
        if valid is not None and not isinstance(valid, bool):
            raise SceneFormatError(f"{pwhere}: 'valid' must be true or false")
        people.append(
            Person(
                id=pid,
                x=_number(p["x"], "x", pwhere),
                y=_number(p["y"], "y", pwhere),
                theta=_number(p["theta"], "theta", pwhere),
                theta_body=None if theta_body is None else _number(theta_body, "theta_body", pwhere),
                valid=valid,
            )
        )
    raw_groups = obj.get("groups", [])
    if not isinstance(raw_groups, list):
        raise SceneFormatError(f"{where}: 'groups' must be a list of lists")
    groups: list[tuple[str, ...]] = []
    owner: dict[str, int] = {}
    for g_index, g in enumerate(raw_groups):
        if not isinstance(g, list):
            raise SceneFormatError(f"{where}: group #{g_index} must be a list of ids")
        members = tuple(str(m) for m in g)
        if len(members) < 2:
            raise SceneFormatError(f"{where}: group #{g_index} has fewer than 2 members {list(members)}")
        if len(set(members)) != len(members):
            raise SceneFormatError(f"{where}: group #{g_index} lists a member twice {list(members)}")
        for m in members:
            if m not in seen:
                raise SceneFormatError(f"{where}: group #{g_index} member '{m}' is not among people")
            if m in owner:
                raise SceneFormatError(f"{where}: person '{m}' is in two groups (#{owner[m]} and #{g_index})")
            owner[m] = g_index
        groups.append(members)
    return Frame(frame=frame_id, people=tuple(people), groups=tuple(groups))


def frame_to_dict(frame: Frame) -> dict[str, Any]:
    """The JSON-ready record of a frame; optional keys are written only when present."""
    people = []
    for p in frame.people:
        d: dict[str, Any] = {"id": p.id, "x": p.x, "y": p.y, "theta": p.theta}
        if p.theta_body is not None:
            d["theta_body"] = p.theta_body
        if p.valid is not None:
            d["valid"] = p.valid
        people.append(d)
    return {"frame": frame.frame, "people": people, "groups": [list(g) for g in frame.groups]}


def read_frames(path: str | Path, orientation: str = "head") -> list[Frame]:
    """Read a JSON-lines scene file.

    Args:
        path: the ``frames.jsonl`` file.
        orientation: ``"head"`` keeps ``theta`` as stored; ``"body"`` uses ``theta_body``.
    """
    path = Path(path)
    if not path.is_file():
        raise SceneFormatError(f"{path}: no such file")
    frames: list[Frame] = []
    ids: set[str] = set()
    with path.open("r", encoding="utf-8") as fh:
        for line_no, line in enumerate(fh, start=1):
            if not line.strip():
                continue
            try:
                obj = json.loads(line)
            except json.JSONDecodeError as exc:
                raise SceneFormatError(f"{path}:{line_no}: bad JSON ({exc.msg} at column {exc.colno})") from None
            frame = frame_from_dict(obj, str(path), line_no)
            if frame.frame in ids:
                raise SceneFormatError(f"{path}:{line_no}: duplicate frame id '{frame.frame}'")
            ids.add(frame.frame)
            try:
                frame = frame.with_orientation(orientation)
            except ValueError as exc:
                raise SceneFormatError(f"{path}:{line_no}: {exc}") from None
            frames.append(frame)
    return frames


def write_frames(path: str | Path, frames: Iterable[Frame]) -> None:
    """Write frames as JSON lines (the same format ``read_frames`` reads)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", encoding="utf-8") as fh:
        for frame in frames:
            fh.write(json.dumps(frame_to_dict(frame), separators=(",", ":")) + "\n")
