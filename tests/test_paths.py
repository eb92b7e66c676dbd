"""common.paths: bundled models found as package data, and records that name no folder of the machine
that wrote them (model manifests included)."""

from __future__ import annotations

import json
import re
import tempfile
from pathlib import Path

import pytest

from common import paths

REPO = Path(__file__).resolve().parents[1]
# "/dir/..." or "~/..." at the start of a word or after "=" (prose such as "8.4 deg / 54 flips" is not a path)
ABSOLUTE = re.compile(r"(?:^|[\s=('\"])((?:/|~/)[\w.$-]+/[\w./$-]*)")


def test_bundled_model_dirs_hold_the_bundled_models() -> None:
    assert (paths.bundled_model_dir("growl") / "default.pt").is_file()
    assert (paths.bundled_model_dir("orientation") / "manifest.json").is_file()
    with pytest.raises(ValueError, match="unknown bundled model kind 'yolo'"):
        paths.bundled_model_dir("yolo")


def test_portable_path_is_relative_to_where_a_reader_finds_the_file(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    shared = tmp_path / "shared"
    (shared / "datasets").mkdir(parents=True)
    monkeypatch.setenv(paths.SHARED_ENV, str(shared))
    assert paths.portable_path(shared / "datasets" / "x" / "frames.jsonl") == "../shared/datasets/x/frames.jsonl"
    assert paths.portable_path(paths.code_root() / "models" / "growl" / "default.pt") == "models/growl/default.pt"
    monkeypatch.chdir(tmp_path)
    assert paths.portable_path(tmp_path / "out" / "m.pt") == "out/m.pt"
    scratch = Path(tempfile.gettempdir()).resolve() / "growl-scratch" / "crops.npz"
    monkeypatch.chdir(REPO)
    assert paths.portable_path(scratch) == "$TMPDIR/growl-scratch/crops.npz"
    assert paths.portable_path(Path.home() / "runs" / "a.pt") == "~/runs/a.pt"
    assert paths.portable_path("/opt/elsewhere/model.pt") == "model.pt"
    assert paths.portable_path("relative/kept.jsonl") == "relative/kept.jsonl"


def test_portable_command_rewrites_only_absolute_paths(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(REPO)
    tmp = Path(tempfile.gettempdir()).resolve()
    argv = ["--data", "salsa_ps", "--out", str(tmp / "o" / "m.pt"), f"--cache={tmp / 'c.npz'}", "--seed", "0"]
    assert paths.portable_command(argv) == "--data salsa_ps --out $TMPDIR/o/m.pt --cache=$TMPDIR/c.npz --seed 0"


def _strings(value: object) -> list[str]:
    if isinstance(value, str):
        return [value]
    if isinstance(value, dict):
        return [s for v in value.values() for s in _strings(v)]
    if isinstance(value, list):
        return [s for v in value for s in _strings(v)]
    return []


@pytest.mark.parametrize("manifest", sorted(str(p.relative_to(REPO)) for p in (REPO / "models").rglob("*.json")))
def test_bundled_manifests_name_no_machine_folder(manifest: str) -> None:
    for s in _strings(json.loads((REPO / manifest).read_text(encoding="utf-8"))):
        found = ABSOLUTE.search(s)
        assert found is None, f"{manifest}: absolute path {found.group(1)!r} in {s[:120]!r}"
