"""The ``cocktail-party-copies`` section of docs/RESULTS.md: every method on both copies of Cocktail Party.

    python -m benchmarks.make_results --section cocktail-party-copies

The issue's reference figure for Cocktail Party (DANTE's 0.883) was measured on DANTE's copy
(``cocktail_party_dante``): the same 320 frames and groups as the GCFF release (``cocktail_party``),
with other orientations. This section runs each method on each copy under folds5 (each copy trains and
tests on itself, never on its twin) and measures how far each copy's orientations point at the group
centre, so the two figures are read side by side. GROWL rows come from the run store
(``benchmarks.growl_seed_runs``), so the GCFF release's row is the growl-seeds section's run.

Environment knobs: GROWL_SEEDS [5] training seeds.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from benchmarks.growl_seed_runs import seed_runs
from benchmarks.results_common import SEEDS, cell, command_line, frames, stat_of
from benchmarks.results_grouping import command
from common.scene import Frame
from services.grouper.evaluation import evaluate

COPIES = (
    ("cocktail_party", "GCFF release (head tracker)"),
    ("cocktail_party_dante", "DANTE's copy (provenance undocumented)"),
)
BASELINES: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("GCFF", "gcff", {}),
    ("GCFF, fixed 70 cm / 30000 cm²", "gcff", {"preset": "cocktail_party"}),
    ("REFORM", "reform", {}),
    ("proximity", "proximity", {}),
)


def facing_alignment(scene: Sequence[Frame]) -> float:
    """Mean cosine between each group member's facing direction and the direction from the member to
    its group's centroid (positions only), over every member of every group of >= 2 in ``scene``:
    1 = everyone faces the group centre, 0 = orientation says nothing about the group."""
    cosines = []
    for frame in scene:
        index = {pid: k for k, pid in enumerate(frame.ids)}
        pos, theta = frame.positions(), frame.orientations()
        for group in frame.groups:
            if len(group) < 2:
                continue
            members = [index[pid] for pid in group]
            centre = pos[members].mean(axis=0)
            for m in members:
                to_centre = centre - pos[m]
                norm = float(np.hypot(*to_centre))
                if norm > 0:
                    cosines.append(float(np.dot(to_centre / norm, (np.cos(theta[m]), np.sin(theta[m])))))
    return float(np.mean(cosines))


def copies_data(log: Callable[[str], None] = lambda m: print(m, flush=True)) -> dict[str, Any]:
    """Each copy's facing alignment, GROWL best from the run store and each baseline under folds5 (about a minute)."""
    growl = seed_runs([("best", data, "folds5", ()) for data, _ in COPIES])
    rows, commands = [], []
    for (data, label), (f23, f1, seconds) in zip(COPIES, growl):
        align = facing_alignment(frames(data))
        setting = f"`{data}`: {label}"
        rows.append(
            {
                "copy": setting,
                "alignment": align,
                "method": f"GROWL best ({SEEDS} seeds)",
                "f1_23": stat_of(f23, keep_values=True),
                "f1_1": stat_of(f1, keep_values=True),
            }
        )
        commands.append({"command": command("growl", {}, SEEDS, data, "folds5", None, "head"), "seconds": seconds})
        log(f"copies {data} GROWL best: {np.mean(f23):.3f} / {np.mean(f1):.3f}")
        for name, method, params in BASELINES:
            t0 = time.perf_counter()
            s = evaluate(method, frames(data), "folds5", params)["summary"]
            rows.append(
                {
                    "copy": setting,
                    "alignment": align,
                    "method": name,
                    **{
                        key: {"mean": float(s[t]["f1"]["mean"]), "std": float(s[t]["f1"]["std"])}
                        for key, t in (("f1_23", "T=2/3"), ("f1_1", "T=1"))
                    },
                }
            )
            commands.append(
                {"command": command(method, params, None, data, "folds5", None, "head"), "seconds": time.perf_counter() - t0}
            )
            log(f"copies {data} {name}: {s['T=2/3']['f1']['mean']:.3f}")
    return {"seeds": SEEDS, "rows": rows, "commands": commands}


def copies_section(data: dict[str, Any]) -> str:
    rows = [
        f"| {r['copy']} | {r['alignment']:.3f} | {r['method']} | {cell(r['f1_23'])} | {cell(r['f1_1'])} |" for r in data["rows"]
    ]
    cmds = [command_line(c["command"], c["seconds"]) for c in data["commands"]]
    seeds = data["seeds"]
    return "\n".join(
        [
            "## Cocktail Party: the GCFF release and DANTE's copy",
            "",
            "The issue's reference figure for Cocktail Party, DANTE's 0.883 at T=2/3, comes from DANTE's copy of the "
            "dataset (`cocktail_party_dante`). It holds the same 320 frames and the same groups as the GCFF release "
            "(`cocktail_party`, the copy every other section uses), with positions within a few centimetres but "
            "different orientations, whose origin DANTE does not document (../shared/datasets/cocktail_party_dante/"
            "README.md). Here every method runs folds5 on each copy separately; no model is trained on one copy "
            'and tested on the other. "facing alignment" is the mean cosine between a group member\'s facing '
            "direction and the direction to its group's centroid (`results_copies.facing_alignment`), over every "
            "member of every group: how much the copy's orientations say about the groups. F1: mean ± std over folds "
            f"for the baselines; for GROWL, mean ± std over {seeds} training seeds of the mean over folds.",
            "",
            "| copy | facing alignment | method | F1 @2/3 | F1 @1 |",
            "| --- | --- | --- | --- | --- |",
            *rows,
            "",
            *cmds,
        ]
    )
