"""Regenerate docs/RESULTS.md, one section at a time.

    python -m benchmarks.make_results                      # every section
    python -m benchmarks.make_results --section grouping   # only these; the others are kept as they are

Each section lives between ``<!-- BEGIN NAME -->`` and ``<!-- END NAME -->``. A section is produced
by a function returning markdown, registered in ``SECTIONS`` as ``name -> "module:function"``; add
one entry to publish a new section (perception, pipeline, ...). A section missing from the file is
appended at the end.
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import sys
from pathlib import Path

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "RESULTS.md"

SECTIONS: dict[str, str] = {
    "grouping": "benchmarks.results_grouping:grouping_section",
    "growl": "benchmarks.results_growl:growl_section",
    "growl-seeds": "benchmarks.results_growl:seeds_section",
    "growl-paper": "benchmarks.results_growl:paper_section",
    "growl-auxiliary": "benchmarks.results_auxiliary:auxiliary_section",
    "growl-synthetic": "benchmarks.results_synthetic:synthetic_section",
    "growl-variants": "benchmarks.results_variants:variants_section",
    "cocktail-party-copies": "benchmarks.results_copies:copies_section",
    "grouping-speed": "benchmarks.bench_grouping:speed_section",
    "growl-training-time": "benchmarks.bench_growl:training_section",
    "pipeline": "benchmarks.bench_pipeline:pipeline_section",
    "perception": "benchmarks.results_perception:perception_section",
    "demo-accuracy": "benchmarks.bench_demo_accuracy:demo_accuracy_section",
    "demo-losses": "benchmarks.bench_demo_losses:demo_losses_section",
}

HEADER = """# Results

Every figure here was measured by the command noted with it. Regenerate with
`python -m benchmarks.make_results [--section NAME ...]`; sections are kept between
`<!-- BEGIN NAME -->` / `<!-- END NAME -->` markers.
"""


def _marker(name: str, end: bool = False) -> str:
    return f"<!-- {'END' if end else 'BEGIN'} {name} -->"


def replace_section(text: str, name: str, body: str) -> str:
    """``text`` with section ``name`` replaced by ``body`` (appended if absent)."""
    block = f"{_marker(name)}\n{body.rstrip()}\n{_marker(name, end=True)}"
    pattern = re.compile(re.escape(_marker(name)) + r".*?" + re.escape(_marker(name, end=True)), re.S)
    if pattern.search(text):
        return pattern.sub(lambda _m: block, text, count=1)
    return text.rstrip() + "\n\n" + block + "\n"


def render(name: str) -> str:
    if name not in SECTIONS:
        raise SystemExit(f"unknown section '{name}' (known: {', '.join(sorted(SECTIONS))})")
    module_name, func_name = SECTIONS[name].split(":")
    return getattr(importlib.import_module(module_name), func_name)()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="regenerate docs/RESULTS.md section by section")
    parser.add_argument("--section", nargs="+", default=None, metavar="NAME", help=f"sections ({', '.join(SECTIONS)})")
    parser.add_argument("--out", default=str(RESULTS), help="the results file (default docs/RESULTS.md)")
    args = parser.parse_args(argv)
    names = args.section or list(SECTIONS)
    for name in names:
        if name not in SECTIONS:
            print(f"make_results: error: unknown section '{name}' (known: {', '.join(sorted(SECTIONS))})", file=sys.stderr)
            return 2
    out = Path(args.out)
    text = out.read_text(encoding="utf-8") if out.is_file() else HEADER
    for name in names:
        print(f"section {name} ...", file=sys.stderr, flush=True)
        text = replace_section(text, name, render(name))
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_suffix(".tmp")
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, out)  # written after every section, so a later failure keeps finished ones
    print(f"wrote {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
