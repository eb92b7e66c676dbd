"""The F1 table the summary plot draws, read from the grouping section's JSON (never from RESULTS.md).

``benchmarks.make_results`` writes ``benchmarks/results/grouping.json``: ``{"section": "grouping", ...,
"data": {"rows": [{"setting", "method", "scores": {"T=2/3": {"f1": {"mean", ...}}, "T=1": ...}}, ...]}}``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

# ``setting -> method -> (F1 @2/3, F1 @1)``
F1Table = dict[str, dict[str, tuple[float, float]]]

DEFAULT_GROUPING_JSON = Path("benchmarks") / "results" / "grouping.json"  # from the repository root


class SummaryDataError(ValueError):
    """The grouping results file is missing a part the summary needs; the message says which."""


def f1_table(data: dict[str, Any], source: str = "grouping data") -> F1Table:
    """``setting -> method -> (F1 @2/3, F1 @1)`` (means over runs) from the grouping section's data."""
    rows = data.get("rows")
    if not isinstance(rows, list):
        raise SummaryDataError(f"{source}: no 'rows' list")
    table: F1Table = {}
    for k, row in enumerate(rows):
        try:
            f23 = float(row["scores"]["T=2/3"]["f1"]["mean"])
            f1 = float(row["scores"]["T=1"]["f1"]["mean"])
            setting, method = str(row["setting"]), str(row["method"])
        except (KeyError, TypeError, ValueError) as exc:
            raise SummaryDataError(f"{source}: row {k} lacks setting, method or scores.T=2/3/T=1.f1.mean ({exc!r})") from exc
        table.setdefault(setting, {})[method] = (f23, f1)
    return table


def read_f1_table(path: str | Path) -> F1Table:
    """:func:`f1_table` of the grouping section's JSON document at ``path``."""
    path = Path(path)
    if not path.is_file():
        raise SummaryDataError(
            f"{path}: no such file (the grouping section's JSON, written by "
            "`python -m benchmarks.make_results --section grouping`)"
        )
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise SummaryDataError(f"{path}: not valid JSON ({exc})") from exc
    if not isinstance(doc, dict) or not isinstance(doc.get("data"), dict):
        raise SummaryDataError(f"{path}: expected a results document with a 'data' object")
    if doc.get("section") != "grouping":
        raise SummaryDataError(f"{path}: holds section {doc.get('section')!r}, not 'grouping'")
    return f1_table(doc["data"], str(path))
