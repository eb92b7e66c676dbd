"""Build docs/RESULTS.md from data: each section is a JSON file its builder writes, rendered to markdown.

    python -m benchmarks.make_results --section grouping [NAME ...]   # build these (measure), then render all
    python -m benchmarks.make_results --render-only                   # re-render every section from its JSON
    python -m benchmarks.make_results --section NAME --text log.md    # a hand-written section's markdown

Every section has a *builder* (runs the measurement or reads a run store, returns a JSON-able dict) and
a *renderer* (that dict -> markdown, nothing else read). ``--section`` calls the builder and writes
``benchmarks/results/<name>.json``: ``{"section", "command", "commit", "date", "data"}``, the command and
the git commit it was built with beside the builder's dict. RESULTS.md is then rendered whole, every
section from its JSON in ``SECTIONS`` order, so the markdown is a function of the JSON files alone (a
test checks that ``--render-only`` reproduces the committed file byte for byte) and no code reads
figures back out of the markdown: a section that quotes another (growl-seeds quotes the grouping
table's baselines) or a plot reads that section's JSON with :func:`load_data`.

A JSON whose figures were carried over from an earlier RESULTS.md rather than rebuilt carries
``"migrated": {"from": ..., "rerun": false}``; its section then ends with a note saying so. A
hand-written section (e.g. a research log: registered as ``Section(None, TEXT_RENDERER)``, no builder)
keeps its markdown in the JSON as ``{"markdown": ...}`` (:func:`text_section`), set with ``--text FILE``.
"""

from __future__ import annotations

import argparse
import datetime as dt
import importlib
import json
import os
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

# The benchmarks run from a checkout (they read ../shared and write docs/), never from an installed package.
ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "RESULTS.md"
DATA_DIR = Path(__file__).resolve().parent / "results"
TEXT_RENDERER = "benchmarks.make_results:text_section"


@dataclass(frozen=True)
class Section:
    """Where a section's builder and renderer live, as ``"module:function"``; ``build`` is ``None`` for
    a hand-written section, whose JSON is its markdown (set with ``--text``)."""

    build: str | None
    render: str


# In the order they appear in docs/RESULTS.md.
SECTIONS: dict[str, Section] = {
    "grouping": Section("benchmarks.results_grouping:grouping_data", "benchmarks.results_grouping:grouping_section"),
    "grouping-speed": Section("benchmarks.bench_grouping:speed_data", "benchmarks.bench_grouping:speed_section"),
    "growl": Section("benchmarks.results_growl:growl_data", "benchmarks.results_growl:growl_section"),
    "growl-seeds": Section("benchmarks.results_growl:seeds_data", "benchmarks.results_growl:seeds_section"),
    "growl-paper": Section("benchmarks.results_growl:paper_data", "benchmarks.results_growl:paper_section"),
    "pipeline": Section("benchmarks.bench_pipeline:pipeline_data", "benchmarks.bench_pipeline:pipeline_section"),
    "perception": Section("benchmarks.results_perception:perception_data", "benchmarks.results_perception:perception_section"),
    "demo-accuracy": Section(
        "benchmarks.bench_demo_accuracy:demo_accuracy_data", "benchmarks.bench_demo_accuracy:demo_accuracy_section"
    ),
    "demo-losses": Section("benchmarks.bench_demo_losses:demo_losses_data", "benchmarks.bench_demo_losses:demo_losses_section"),
    "growl-auxiliary": Section("benchmarks.results_auxiliary:auxiliary_data", "benchmarks.results_auxiliary:auxiliary_section"),
    "growl-synthetic": Section("benchmarks.results_synthetic:synthetic_data", "benchmarks.results_synthetic:synthetic_section"),
    "growl-variants": Section("benchmarks.results_variants:variants_data", "benchmarks.results_variants:variants_section"),
    "cocktail-party-copies": Section("benchmarks.results_copies:copies_data", "benchmarks.results_copies:copies_section"),
    "growl-training-time": Section("benchmarks.bench_growl:training_data", "benchmarks.bench_growl:training_section"),
    "grouper-step": Section(
        "benchmarks.bench_grouper_step:grouper_step_data", "benchmarks.bench_grouper_step:grouper_step_section"
    ),
    "secure-split": Section(
        "benchmarks.bench_secure_split:secure_split_data", "benchmarks.bench_secure_split:secure_split_section"
    ),
    "many-robots": Section("benchmarks.bench_many_robots:many_robots_data", "benchmarks.bench_many_robots:many_robots_section"),
    "facing-smoothing": Section(
        "benchmarks.bench_facing_smoothing:facing_smoothing_data", "benchmarks.bench_facing_smoothing:facing_smoothing_section"
    ),
    "temporal-grouping": Section("benchmarks.results_temporal:temporal_data", "benchmarks.results_temporal:temporal_section"),
    "temporal-input-smoothing": Section(
        "benchmarks.temporal_input_smoothing:smoothing_data", "benchmarks.temporal_input_smoothing:smoothing_section"
    ),
    "tracking": Section("benchmarks.bench_tracking_demo:tracking_data", "benchmarks.bench_tracking_demo:tracking_section"),
    "fuzz": Section("benchmarks.bench_fuzz:fuzz_data", "benchmarks.bench_fuzz:fuzz_section"),
    "ros-camera": Section("benchmarks.bench_ros_camera:ros_camera_data", "benchmarks.bench_ros_camera:ros_camera_section"),
    "ros-bridge": Section("benchmarks.bench_ros_bridge:ros_bridge_data", "benchmarks.bench_ros_bridge:ros_bridge_section"),
    "live-view": Section("benchmarks.bench_live_view:live_view_data", "benchmarks.bench_live_view:live_view_section"),
    # what was tried and learnt, moved from the README (hand-written: --section research-log --text FILE)
    "research-log": Section(None, TEXT_RENDERER),
}

HEADER = """# Results

Every figure here was measured by the command noted with it. Each section is rendered from its JSON
file, `benchmarks/results/<section>.json`, which holds the figures with the command and the git commit
they were built at: `python -m benchmarks.make_results --section NAME` measures and rewrites one,
`python -m benchmarks.make_results --render-only` renders this file from them. A section whose figures
were carried over from an earlier version of this file, not rebuilt, says so at its end.
"""


class ResultsError(Exception):
    """A section that cannot be built or rendered (unknown name, missing or malformed JSON)."""


def _resolve(spec: str) -> Callable[..., Any]:
    module_name, func_name = spec.split(":")
    return getattr(importlib.import_module(module_name), func_name)


def _section(name: str) -> Section:
    if name not in SECTIONS:
        raise ResultsError(f"unknown section '{name}' (known: {', '.join(sorted(SECTIONS))})")
    return SECTIONS[name]


def data_file(name: str, data_dir: Path = DATA_DIR) -> Path:
    return data_dir / f"{name}.json"


def load_document(name: str, data_dir: Path = DATA_DIR) -> dict[str, Any]:
    """The JSON document of section ``name``: ``{"section", "command", "commit", "date", "data", ...}``."""
    path = data_file(name, data_dir)
    if not path.is_file():
        raise ResultsError(
            f"{path}: no data for section '{name}'; build it with `python -m benchmarks.make_results --section {name}`"
        )
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ResultsError(f"{path}: not valid JSON ({exc})") from exc
    if not isinstance(doc, dict) or not isinstance(doc.get("data"), dict):
        raise ResultsError(
            f"{path}: expected a results document with a 'data' object (the builder's figures); a file written by "
            f"the benchmark itself is wrapped by `python -m benchmarks.make_results --section {name}`"
        )
    if doc.get("section") != name:
        raise ResultsError(f"{path}: holds section {doc.get('section')!r}, expected {name!r}")
    return doc


def load_data(name: str, data_dir: Path = DATA_DIR) -> dict[str, Any]:
    """The figures of section ``name`` (what its builder returned): how one section quotes another."""
    return load_document(name, data_dir)["data"]


def _git(*args: str) -> str:
    try:
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def write_document(
    name: str, data: dict[str, Any], command: str, data_dir: Path = DATA_DIR, extra: dict[str, Any] | None = None
) -> Path:
    """Write section ``name``'s JSON: the builder's ``data`` with the command, commit and date of the build."""
    doc: dict[str, Any] = {
        "section": name,
        "command": command,
        "commit": _git("rev-parse", "HEAD"),
        "uncommitted_changes": _git("status", "--porcelain", "--untracked-files=no") not in ("", "unknown"),
        "date": dt.datetime.now(dt.UTC).replace(microsecond=0).isoformat(),
        **(extra or {}),
        "data": data,
    }
    path = data_file(name, data_dir)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(doc, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    os.replace(tmp, path)
    return path


def text_section(data: dict[str, Any]) -> str:
    """Renderer of a hand-written section: its JSON is the markdown itself."""
    if not isinstance(data.get("markdown"), str):
        raise ResultsError("a hand-written section's data needs a 'markdown' string")
    return data["markdown"]


def migration_note(doc: dict[str, Any]) -> str:
    """The line that ends a section whose figures were carried over instead of rebuilt ('' otherwise)."""
    migrated = doc.get("migrated")
    if not migrated or migrated.get("rerun", True):
        return ""
    return (
        f"_Figures carried over from {migrated['from']}, not rebuilt since; rebuild with "
        f"`python -m benchmarks.make_results --section {doc['section']}`._"
    )


def render_section(name: str, doc: dict[str, Any]) -> str:
    """The markdown of one section, between its markers: the renderer's text, then any migration note."""
    body = _resolve(_section(name).render)(doc["data"]).rstrip()
    note = migration_note(doc)
    if note:
        body += "\n\n" + note
    return f"<!-- BEGIN {name} -->\n{body}\n<!-- END {name} -->"


def render_document(data_dir: Path = DATA_DIR) -> str:
    """RESULTS.md: the header, then every registered section rendered from its JSON."""
    blocks = [render_section(name, load_document(name, data_dir)) for name in SECTIONS]
    return HEADER + "\n" + "\n\n".join(blocks) + "\n"


def build(name: str, data_dir: Path = DATA_DIR, text: Path | None = None) -> Path:
    """Run section ``name``'s builder (or read ``text`` for a hand-written one) and write its JSON."""
    section = _section(name)
    if section.build is None:
        if text is None:
            raise ResultsError(f"section '{name}' is hand-written: give its markdown with --text FILE")
        if not text.is_file():
            raise ResultsError(f"--text {text}: no such file")
        data: dict[str, Any] = {"markdown": text.read_text(encoding="utf-8")}
        command = f"python -m benchmarks.make_results --section {name} --text {text}"
    else:
        if text is not None:
            raise ResultsError(f"--text is for hand-written sections; '{name}' has a builder")
        data = _resolve(section.build)()
        if not isinstance(data, dict):
            raise ResultsError(f"builder of '{name}' returned {type(data).__name__}, expected a dict")
        command = f"python -m benchmarks.make_results --section {name}"
    return write_document(name, data, command, data_dir)


def _write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.make_results", description="build results sections (JSON) and render docs/RESULTS.md from them"
    )
    parser.add_argument("--section", nargs="+", default=None, metavar="NAME", help=f"sections to build ({', '.join(SECTIONS)})")
    parser.add_argument("--render-only", action="store_true", help="re-render every section from its JSON, measure nothing")
    parser.add_argument("--text", type=Path, default=None, help="markdown file of a hand-written section (with --section NAME)")
    parser.add_argument("--out", type=Path, default=RESULTS, help="the results file (default docs/RESULTS.md)")
    parser.add_argument("--data-dir", type=Path, default=DATA_DIR, help="the sections' JSON files (default benchmarks/results)")
    args = parser.parse_args(argv)
    try:
        if args.render_only == bool(args.section):
            raise ResultsError("give --section NAME ... (build, then render) or --render-only (render only), not both or neither")
        for name in args.section or ():
            _section(name)
        for name in args.section or ():
            print(f"section {name} ...", file=sys.stderr, flush=True)
            print(f"wrote {build(name, args.data_dir, args.text)}", file=sys.stderr)
        _write_atomic(args.out, render_document(args.data_dir))
    except ResultsError as exc:
        print(f"make_results: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
