"""One-off: write the JSON of the sections that are not rebuilt now from docs/RESULTS.md at commit af790cd.

    python -m benchmarks.migrate_results_once [SECTION ...]

Each section's markdown is parsed back into the data its builder returns, marked
``"migrated": {"from": "docs/RESULTS.md at commit af790cd", "rerun": false}``, and checked: its renderer
must give back the section's markdown exactly. Deleted once the JSON files are committed.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from typing import Any, Callable

from benchmarks import make_results

COMMIT = "af790cd"
FROM = f"docs/RESULTS.md at commit {COMMIT}"


def old_text() -> str:
    return subprocess.run(["git", "show", f"{COMMIT}:docs/RESULTS.md"], cwd=make_results.ROOT, capture_output=True,
                          text=True, check=True).stdout


def body(text: str, name: str) -> str:
    m = re.search(rf"<!-- BEGIN {re.escape(name)} -->\n(.*?)\n<!-- END {re.escape(name)} -->", text, re.S)
    if not m:
        raise SystemExit(f"{name}: not in {FROM}")
    return m.group(1)


def cells(line: str) -> list[str]:
    assert line.startswith("| ") and line.endswith(" |"), line
    return [c.strip() for c in line[2:-2].split(" | ")]


def table(lines: list[str], header_start: str) -> list[list[str]]:
    """The rows (cells) of the first table whose header line starts with ``header_start``."""
    i = next(k for k, line in enumerate(lines) if line.startswith(header_start))
    rows = []
    for line in lines[i + 2:]:
        if not line.startswith("|"):
            break
        rows.append(cells(line))
    return rows


def stat(text: str) -> dict[str, Any]:
    parts = text.split(" ± ")
    return {"mean": float(parts[0]), "std": float(parts[1]) if len(parts) > 1 else None}


def commands(lines: list[str], start: int = 0) -> list[tuple[str, str]]:
    """Indented reproduce lines from ``start`` on (the first block): (command, what follows '#')."""
    out = []
    started = False
    for line in lines[start:]:
        if line.startswith("    "):
            started = True
            cmd, _, note = line[4:].partition("   # ")
            out.append((cmd, note))
        elif started:
            break
    return out


def seconds(note: str) -> float:
    assert note.endswith(" s"), note
    return float(note[:-2])


def first_index(lines: list[str], prefix: str) -> int:
    return next(k for k, line in enumerate(lines) if line.startswith(prefix))


def grouping(text: str) -> dict[str, Any]:
    lines = text.splitlines()
    main = table(lines, "| setting | method | P @2/3")
    details = table(lines, "| setting | method | frame-mean F1")
    cmds = commands(lines, first_index(lines, "Reproduce the whole table"))
    assert len(main) == len(details) == len(cmds)
    rows = []
    for m, d, (cmd, note) in zip(main, details, cmds):
        assert m[:2] == d[:2]
        no_det, no_truth, both = (int(x) for x in d[5].split(" / "))
        rows.append({
            "setting": m[0], "method": m[1], "runs": int(m[9]),
            "scores": {"T=2/3": {"precision": stat(m[2]), "recall": stat(m[3]), "f1": stat(m[4]), "mean_frame_f1": stat(d[2])},
                       "T=1": {"precision": stat(m[5]), "recall": stat(m[6]), "f1": stat(m[7]), "mean_frame_f1": stat(d[3])},
                       "growl_compat": {"f1": stat(m[8])}},
            "test_frames": int(d[4]), "degenerate": {"no_detection": no_det, "no_truth": no_truth, "both_empty": both},
            "selected_models": re.findall(r"`([^`]*)`", d[6]), "command": cmd, "seconds": seconds(note),
        })
    return {"rows": rows}


def growl(text: str) -> dict[str, Any]:
    lines = text.splitlines()
    ablation_data = re.search(r"Generated with GROWL_ABLATION_DATA=(\S+) ", text).group(1).split(",")
    seeds = int(re.search(r"GROWL: mean ± std over (\d+) training seeds", text).group(1))
    transfer_rows = table(lines, "| setting | method | F1 @2/3 | F1 @1 | model")
    transfer_cmds = commands(lines, first_index(lines, "| setting | method | F1 @2/3 | F1 @1 | model"))
    transfer = []
    for r, (cmd, note) in zip(transfer_rows, transfer_cmds, strict=True):
        f23 = stat(r[2])
        model: str | None = r[4]
        if r[4].endswith(tuple("0123456789")) and " seeds: " in r[4]:
            n, _, values = r[4].partition(" seeds: ")
            f23["values"] = [float(v) for v in values.split(", ")]
            assert len(f23["values"]) == int(n)
            model = None
        transfer.append({"setting": r[0], "method": r[1], "f1_23": f23, "f1_1": stat(r[3]), "model": model,
                         "command": cmd, "seconds": seconds(note)})
    head = lines[first_index(lines, "| configuration | name |")]
    settings = [h.removesuffix(" F1 @2/3 / @1") for h in cells(head)[2:]]
    ablation_rows = []
    for r in table(lines, "| configuration | name |"):
        scores = []
        for c in r[2:]:
            a, b = c.split(" / ")
            scores.append({"T=2/3": float(a), "T=1": float(b)})
        ablation_rows.append({"label": r[0], "name": r[1].strip("`"), "f1": scores})
    ablation_cmds = [{"command": c, "seconds": seconds(n)} for c, n in commands(lines, first_index(lines, "| configuration | name |"))]
    m = re.search(r"model `([^`]+)` \(sha256 ([0-9a-f]+)\), threshold ([0-9.]+)", text)
    speed_rows = [{"people": int(r[0]), "total_ms": float(r[1]), "network_ms": float(r[2]), "grouping_ms": float(r[3]), "cpu_ms": float(r[4])}
                  for r in table(lines, "| people | predict total")]
    speed = {"model_id": m.group(1), "sha256": m.group(2), "threshold": float(m.group(3)), "frames": 40, "rows": speed_rows}
    figures = [{"alt": a, "path": p} for a, p in re.findall(r"^!\[([^\]]*)\]\(([^)]*)\)$", text, re.M)]
    return {"seeds": seeds, "transfer": transfer,
            "ablations": {"data": ablation_data, "settings": settings, "rows": ablation_rows, "commands": ablation_cmds},
            "speed": speed, "figures": figures}


def growl_paper(text: str) -> dict[str, Any]:
    lines = text.splitlines()
    repeats = int(re.search(r"salsa_ps, (\d+) repeats", text).group(1))
    rows = []
    for r in table(lines, "| method | ps F1 @2/3"):
        it = iter(r[1:10])
        scores = {part: {key: stat(next(it)) for key in ("T=2/3", "T=1", "compat")} for part in ("ps", "cpp", "all")}
        published = r[10] if len(r) > 10 else ""
        rows.append({"method": r[0], "scores": scores, "published": stat(published) if published else None})
    cmds = [{"command": c, "note": n} for c, n in commands(lines, first_index(lines, "Why ours differ"))]
    return {"repeats": repeats, "rows": rows, "commands": cmds}


def auxiliary(text: str) -> dict[str, Any]:
    lines = text.splitlines()
    g = re.search(r"Generated with AUX_SEEDS=(\d+)(?: AUX_SETTINGS=(\S+))? \(", text)
    rows = []
    cmds = commands(lines, first_index(lines, "| setting | method | F1 @2/3 | F1 @1 | seeds |"))
    for r, (cmd, note) in zip(table(lines, "| setting | method | F1 @2/3 | F1 @1 | seeds |"), cmds, strict=True):
        rows.append({"setting": r[0], "method": r[1], "f1_23": stat(r[2]), "f1_1": stat(r[3]), "seeds": int(r[4]),
                     "command": cmd, "seconds": seconds(note)})
    return {"seeds": int(g.group(1)), "settings": g.group(2) or "",
            "repeat": int(re.search(r"\(repeated (\d+) times\)", text).group(1)),
            "max_steps": int(re.search(r"`max_steps=(\d+)`", text).group(1)), "rows": rows}


def synthetic(text: str) -> dict[str, Any]:
    lines = text.splitlines()
    g = re.search(r"Generated with SYNTH_SEEDS=(\d+)(?: SYNTH_SETTINGS=(\S+))? \(", text)
    head = "| setting | GROWL "
    cmds = commands(lines, first_index(lines, head))
    synthesize = cmds[0][0]
    rows = []
    for r, (cmd, note) in zip(table(lines, head), cmds[1:], strict=True):
        rows.append({"setting": r[0], "label": r[1], "f1_23": stat(r[2]), "f1_1": stat(r[3]), "seeds": int(r[4]),
                     "command": cmd, "seconds": seconds(note)})
    return {"config": re.search(r"GROWL `([^`]+)` \(one network", text).group(1),
            "synthetic_frames": int(re.search(r"plus (\d+) synthetic", text).group(1)),
            "seeds": int(g.group(1)), "settings": g.group(2) or "", "synthesize_command": synthesize, "rows": rows}


def training_time(text: str) -> dict[str, Any]:
    rows = []
    for r in table(text.splitlines(), "| what | frames (train + validation)"):
        train, val = (int(x) for x in r[1].split(" + "))
        plan = None
        if r[2] != "-":
            members, epochs = (int(x) for x in r[2].split(" x "))
            plan = {"members": members, "epochs": epochs}
        rows.append({"what": r[0], "frames": [train, val], "plan": plan, "seconds": float(r[3])})
    return {"rows": rows}


def demo_accuracy(text: str) -> dict[str, Any]:
    lines = text.splitlines()
    window = re.search(r"frames (\d+)\.\.(\d+)", text)
    cmd = re.search(r"--seeds ([\d ]+) --oracle ([a-z ]+)$", text, re.M)
    labels = {"network": "none", "true": "theta"}

    def number(s: str) -> float | None:
        return None if s == "None" else float(s)

    rows = [{"seed": int(r[1]), "oracle": labels[r[0]], "f1": float(r[2]), "precision": float(r[3]), "recall": float(r[4]),
             "orientation_mae_deg": number(r[5]), "orientation_flip_rate": number(r[6])}
            for r in table(lines, "| orientation | seed | F1 @2/3")]
    return {"window": [int(window.group(1)), int(window.group(2)) + 1], "seeds": [int(s) for s in cmd.group(1).split()],
            "oracles": cmd.group(2).split(), "rows": rows}


def demo_losses(text: str) -> dict[str, Any]:
    lines = text.splitlines()
    head = lines[first_index(lines, "| detector | counterfactual |")]
    seeds = [int(c.removeprefix("seed ")) for c in cells(head)[2:-1]]
    detectors: dict[str, Any] = {}
    for r in table(lines, "| detector | counterfactual |"):
        d = detectors.setdefault(r[0], {"counterfactuals": {}})
        d["counterfactuals"][r[1]] = {"per_seed": [{"f1": float(x)} for x in r[2:-1]], "mean_f1": float(r[-1])}
    pattern = re.compile(
        r"^- (\w+) detector: (\d+) true person-frames, (\d+) missed, (\d+) false positives \((\d+) of them boxes of a missed "
        r"true person with IoU 0\.3-0\.5\), median position error ([0-9.]+|None) m; (\d+) of (\d+) matched person-frames "
        r"flipped \(> 90 deg\): (\d+) in tracks flipped in most of their frames, (\d+) in half, (\d+) in a minority "
        r"\(>= 2 flipped\), (\d+) isolated, (\d+) in one-frame tracks; median flip-TTA disagreement ([0-9.]+|None) deg "
        r"\(flipped\) vs ([0-9.]+|None) deg \(not flipped\)\.$", re.M)
    for m in pattern.finditer(text):
        g = m.groups()
        num = lambda s: None if s == "None" else float(s)  # noqa: E731
        d = detectors[g[0]]
        d["detection"] = {"true_people": int(g[1]), "missed": int(g[2]), "false_positives": int(g[3]), "partial_boxes": int(g[4]),
                          "position_error_median_m": num(g[5])}
        d["flip_persistence"] = {"flipped": int(g[6]), "frames": int(g[7]), "majority": int(g[8]), "half": int(g[9]),
                                 "minority": int(g[10]), "isolated": int(g[11]), "single": int(g[12])}
        d["tta_disagreement_median_deg"] = {"flipped": num(g[13]), "not_flipped": num(g[14])}
    assert all("detection" in d for d in detectors.values())
    return {"seeds": seeds, "detectors": detectors}


PARSERS: dict[str, Callable[[str], dict[str, Any]]] = {
    "grouping": grouping, "growl": growl, "growl-paper": growl_paper, "growl-auxiliary": auxiliary,
    "growl-synthetic": synthetic, "growl-training-time": training_time,
    "demo-accuracy": demo_accuracy, "demo-losses": demo_losses,
}
# until their renderers exist (their module's owner edits it first), kept as their markdown
AS_TEXT = {"demo-accuracy", "demo-losses"}


def main(argv: list[str]) -> int:
    text = old_text()
    date = subprocess.run(["git", "log", "-1", "--format=%cI", COMMIT], cwd=make_results.ROOT, capture_output=True,
                          text=True, check=True).stdout.strip()
    sha = subprocess.run(["git", "rev-parse", COMMIT], cwd=make_results.ROOT, capture_output=True, text=True, check=True).stdout.strip()
    failed = 0
    for name in argv or list(PARSERS):
        old = body(text, name)
        data = {"markdown": old} if name in AS_TEXT and "--structured" not in sys.argv else PARSERS[name](old)
        doc = {"section": name, "command": f"python -m benchmarks.make_results --section {name}", "commit": sha,
               "uncommitted_changes": False, "date": date, "migrated": {"from": FROM, "rerun": False}, "data": data}
        path = make_results.data_file(name)
        path.write_text(json.dumps(doc, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
        renderer = make_results.text_section if "markdown" in data else make_results._resolve(make_results.SECTIONS[name].render)
        new = renderer(json.loads(path.read_text(encoding="utf-8"))["data"]).rstrip()
        if new != old:
            failed += 1
            import difflib

            print(f"{name}: rendered markdown differs", file=sys.stderr)
            sys.stderr.writelines(difflib.unified_diff(old.splitlines(True), (new + "\n").splitlines(True), "old", "new", n=0))
        else:
            print(f"{name}: wrote {path}, renders back identically", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main([a for a in sys.argv[1:] if not a.startswith("--")]))
