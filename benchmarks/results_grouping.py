"""The ``grouping`` section of docs/RESULTS.md: every grouping method on every benchmark setting.

``grouping_data`` measures (benchmarks/results/grouping.json), ``grouping_section`` renders it and
``f1_table`` (from the summary plot's module) is what other sections and the plot read from it.
Extend ``GROUPING_METHODS`` to add rows (e.g. GROWL); ``SETTINGS`` lists the data and protocols.

``GROWL_GROUPING_ONLY=gcff,reform,...`` (method names) rebuilds only those methods' rows and carries the
others over from the committed JSON, each such row keeping the commit it was measured at
(``carried_over``); the section lists them. It is how a change to the baselines is re-measured without
retraining every GROWL model (about 15 min of one core).
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from typing import Any

from benchmarks.results_common import cell, command_line, setting_label
from common.paths import dataset_file
from common.scene_io import read_frames
from services.grouper.evaluation import evaluate
from services.grouper.plots.summary_table import f1_table

__all__ = ["GROUPING_METHODS", "SETTINGS", "command", "f1_table", "grouping_data", "grouping_section"]

DATA_ARG = "../shared/datasets/{name}/frames.jsonl"  # as written in the reproduce commands (repo root)

# (row label, method name, --set parameters, --seeds); growl rows are appended by the GROWL work.
GROUPING_METHODS: list[tuple[str, str, dict[str, Any], int | None]] = [
    ("GCFF", "gcff", {}, None),
    ("GCFF, fixed 70 cm / 30000 cm²", "gcff", {"preset": "cocktail_party"}, None),
    ("REFORM", "reform", {}, None),
    ("proximity", "proximity", {}, None),
    ("one-group", "one-group", {}, None),
    ("GROWL paper", "growl-paper", {}, None),
    ("GROWL best", "growl", {}, None),
]

# (test data, protocol, training data for 'cross', orientation)
SETTINGS: list[tuple[str, str, str | None, str]] = [
    ("salsa_ps", "temporal", None, "head"),
    ("salsa_cpp", "cross", "salsa_ps", "head"),
    ("cocktail_party", "folds5", None, "head"),
    ("coffeebreak", "folds5", None, "head"),
]


def command(
    method: str,
    params: dict[str, Any],
    seeds: int | None,
    data: str,
    protocol: str,
    train: str | Sequence[str] | None,
    orientation: str,
    extra: Sequence[str] = (),
) -> str:
    """The ``evaluate`` command line of one row: ``train`` is one dataset name or several, ``extra``
    arguments (e.g. ``--auxiliary ...``) go after the protocol."""
    parts = ["python -m services.grouper evaluate", f"--method {method}", f"--data {DATA_ARG.format(name=data)}"]
    names = [train] if isinstance(train, str) else list(train or ())
    if names:
        parts.append("--train " + " ".join(DATA_ARG.format(name=n) for n in names))
    parts.append(f"--protocol {protocol}")
    if orientation != "head":
        parts.append(f"--orientation {orientation}")
    parts += list(extra)
    if seeds:
        parts.append(f"--seeds {seeds}")
    parts += [f"--set {k}={v}" for k, v in params.items()]
    return " ".join(parts)


def _stat(summary_stat: dict[str, float], runs: int) -> dict[str, float | None]:
    """An ``evaluate`` summary figure as a stat (no std for a single split)."""
    return {"mean": float(summary_stat["mean"]), "std": None if runs == 1 else float(summary_stat["std"])}


ONLY_ENV = "GROWL_GROUPING_ONLY"


def _carried_rows(only: set[str]) -> dict[tuple[str, str], dict[str, Any]]:
    """The committed rows of the methods not rebuilt, keyed by (setting, row label), each marked with the
    commit (or migration) its figures come from."""
    from benchmarks.make_results import load_document  # the registry imports this module

    doc = load_document("grouping")
    origin = doc["migrated"]["from"] if doc.get("migrated") else f"commit {doc['commit'][:7]}"
    labels = {label for label, method, _, _ in GROUPING_METHODS if method not in only}
    out = {}
    for row in doc["data"]["rows"]:
        if row["method"] in labels:
            out[(row["setting"], row["method"])] = {**row, "carried_over": row.get("carried_over", origin)}
    return out


def grouping_data() -> dict[str, Any]:
    """Every method of ``GROUPING_METHODS`` on every setting of ``SETTINGS`` (minutes for the baselines,
    about 15 min of one core for the GROWL best rows); see ``GROWL_GROUPING_ONLY`` above."""
    only = {m.strip() for m in os.environ.get(ONLY_ENV, "").split(",") if m.strip()}
    unknown = only - {method for _, method, _, _ in GROUPING_METHODS}
    if unknown:
        raise ValueError(f"{ONLY_ENV}: unknown method(s) {sorted(unknown)}")
    carried = _carried_rows(only) if only else {}
    rows = []
    cache: dict[tuple[str, str], list] = {}

    def frames(name: str, orientation: str):
        if (name, orientation) not in cache:
            cache[(name, orientation)] = read_frames(dataset_file(name), orientation=orientation)
        return cache[(name, orientation)]

    for data, protocol, train, orientation in SETTINGS:
        for label, method, params, seeds in GROUPING_METHODS:
            if only and method not in only:
                key = (setting_label(data, protocol, train), label)
                if key not in carried:
                    raise ValueError(f"{ONLY_ENV}: no committed row {key} to carry over; rebuild it too")
                rows.append(carried[key])
                continue
            t0 = time.perf_counter()
            result = evaluate(
                method,
                frames(data, orientation),
                protocol,
                params,
                frames(train, orientation) if train else None,
                seeds,
            )
            elapsed = time.perf_counter() - t0
            s, n = result["summary"], result["summary"]["runs"]
            scores = {t: {k: _stat(s[t][k], n) for k in ("precision", "recall", "f1", "mean_frame_f1")} for t in ("T=2/3", "T=1")}
            rows.append(
                {
                    "setting": setting_label(data, protocol, train),
                    "method": label,
                    "runs": n,
                    "scores": {**scores, "growl_compat": {"f1": _stat(s["growl_compat"]["f1"], n)}},
                    "test_frames": sum(r["n_test"] for r in result["runs"]),
                    "degenerate": {
                        k: sum(r["scores"]["T=2/3"]["degenerate"][k] for r in result["runs"])
                        for k in ("no_detection", "no_truth", "both_empty")
                    },
                    "selected_models": sorted({r["model_id"] for r in result["runs"]}),
                    "command": command(method, params, seeds, data, protocol, train, orientation),
                    "seconds": elapsed,
                }
            )
    return {"rows": rows, "rebuilt_methods": sorted(only) if only else "all"}


def grouping_section(data: dict[str, Any]) -> str:
    rows, details, commands = [], [], []
    carried = [f"{r['setting']} / {r['method']} ({r['carried_over']})" for r in data["rows"] if r.get("carried_over")]
    for r in data["rows"]:
        s, d = r["scores"], r["degenerate"]
        cells = [cell(s[t][k]) for t in ("T=2/3", "T=1") for k in ("precision", "recall", "f1")]
        rows.append(
            f"| {r['setting']} | {r['method']} | " + " | ".join(cells) + f" | {cell(s['growl_compat']['f1'])} | {r['runs']} |"
        )
        details.append(
            f"| {r['setting']} | {r['method']} | {cell(s['T=2/3']['mean_frame_f1'])} | {cell(s['T=1']['mean_frame_f1'])} | "
            f"{r['test_frames']} | {d['no_detection']} / {d['no_truth']} / {d['both_empty']} | "
            + "; ".join(f"`{m}`" for m in r["selected_models"])
            + " |"
        )
        commands.append(command_line(r["command"], r["seconds"]))
    return "\n".join(
        [
            "## Grouping (Setti metric)",
            "",
            "Setti's F1 (REFERENCES.md §2.5–2.6): per frame, a ground-truth group is matched by a detected group",
            "with |g ∩ d| / max(|g|, |d|) >= T; F1 of the frame-mean precision and recall. Singletons ignored.",
            "Protocols (services/grouper/protocols.py): `temporal` = contiguous 60/20/20 train/validation/test;",
            "`cross` = train on all of salsa_ps (last 20 % as validation), test on all of salsa_cpp; `folds5` =",
            "DANTE's five contiguous folds, validation beside the test fold (coffeebreak: Seq1 then Seq2 in",
            "file order, so one fold spans both). Hyperparameters are chosen on validation frames only: GCFF",
            "stride/MDL by F1 at T=2/3, REFORM classifier and hyperparameter by F1 at T=1, proximity distance",
            "by F1 at T=2/3. Orientation: head (SALSA `theta`). ± is the std over folds (ddof = 1); a single",
            'split has none. "GROWL-compat" is the lenient scorer of the GROWL paper (common/growl_compat_metric.py),',
            'shown only to explain the paper\'s numbers: it gives one-group 1.0. "GCFF, fixed 70 cm / 30000 cm²" is',
            "GCFF with its published Cocktail Party setting and no tuning (the setting GROWL's paper cites for its",
            "GCFF baseline, here in the units it was made for); on cocktail_party it was chosen by GCFF's authors",
            "on these very frames, so that row is not a held-out result.",
            "",
            "| setting | method | P @2/3 | R @2/3 | F1 @2/3 | P @1 | R @1 | F1 @1 | GROWL-compat F1 | runs |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
            *rows,
            "",
            "Secondary figures: mean of per-frame F1 (not the canonical number), test frames summed over runs,",
            "degenerate test frames (no detected group / no true group / neither; Setti scores them P, R =",
            "1, 0 / 0, 1 / 1, 1), and the model each run selected on its validation frames.",
            "",
            "| setting | method | frame-mean F1 @2/3 | frame-mean F1 @1 | test frames | degenerate | selected model(s) |",
            "| --- | --- | --- | --- | --- | --- | --- |",
            *details,
            "",
            *(
                [
                    f"This build ({ONLY_ENV}={','.join(data['rebuilt_methods'])}) re-measured only those methods; "
                    "rows carried over from an earlier build: " + "; ".join(carried) + ".",
                    "",
                ]
                if carried
                else []
            ),
            "Reproduce the whole table with `python -m benchmarks.make_results --section grouping`, or one row with",
            "(from the repository root; the time each took here on one shared core is noted):",
            "",
            *commands,
        ]
    )
