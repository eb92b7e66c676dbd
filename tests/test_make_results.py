"""docs/RESULTS.md is rendered from the sections' JSON: builders write the JSON, renderers are pure,
``--render-only`` reproduces the committed file, sections quote each other through their JSON."""

import json
import subprocess
import sys
import types

import pytest

from benchmarks import make_results
from benchmarks.bench_growl import training_section
from benchmarks.results_grouping import GROUPING_METHODS, SETTINGS, command, grouping_section

MIGRATED = {"from": "docs/RESULTS.md at commit af790cd", "rerun": False}


def test_render_only_reproduces_the_committed_results_file(tmp_path):
    """The committed RESULTS.md is exactly what the committed JSON files render to (keeps them in sync)."""
    out = tmp_path / "RESULTS.md"
    assert make_results.main(["--render-only", "--out", str(out)]) == 0
    assert out.read_bytes() == make_results.RESULTS.read_bytes()


def test_every_section_has_its_json_in_registry_order():
    text = make_results.RESULTS.read_text(encoding="utf-8")
    begins = [
        line.removeprefix("<!-- BEGIN ").removesuffix(" -->") for line in text.splitlines() if line.startswith("<!-- BEGIN ")
    ]
    assert begins == list(make_results.SECTIONS)
    for name in make_results.SECTIONS:
        doc = make_results.load_document(name)
        assert doc["command"].startswith("python -m benchmarks.")  # the command that measured the figures
        assert doc["commit"] and doc["date"]
        if "migrated" in doc:  # carried over from the markdown: said so in the JSON and in the section
            assert doc["migrated"] == MIGRATED
            assert (
                "_Figures carried over from docs/RESULTS.md at commit af790cd, not rebuilt"
                in text.split(f"<!-- BEGIN {name} -->")[1].split("<!-- END")[0]
            )


def test_training_time_renderer_gives_its_table():
    data = {
        "rows": [
            {"what": "GROWL paper", "frames": [310, 77], "plan": {"members": 1, "epochs": 100}, "seconds": 9.04},
            {"what": "GCFF", "frames": [310, 77], "plan": None, "seconds": 8.06},
        ]
    }
    text = training_section(data)
    assert text.startswith("## GROWL training time\n")
    assert text.endswith(
        "| what | frames (train + validation) | networks x epochs | seconds |\n"
        "| --- | --- | --- | --- |\n"
        "| GROWL paper | 310 + 77 | 1 x 100 | 9.0 |\n"
        "| GCFF | 310 + 77 | - | 8.1 |"
    )


def test_grouping_renderer_writes_one_run_without_std_and_folds_with_it():
    def stat(mean, std):
        return {"mean": mean, "std": std}

    def row(method, runs, std):
        t = {k: stat(v, std) for k, v in (("precision", 0.9), ("recall", 0.8), ("f1", 0.85), ("mean_frame_f1", 0.84))}
        return {
            "setting": "x (folds5)",
            "method": method,
            "runs": runs,
            "scores": {"T=2/3": t, "T=1": t, "growl_compat": {"f1": stat(1.0, std)}},
            "test_frames": 12,
            "degenerate": {"no_detection": 1, "no_truth": 0, "both_empty": 2},
            "selected_models": ["m(a=1)", "m(a=2)"],
            "command": "python -m x",
            "seconds": 12.4,
        }

    text = grouping_section({"rows": [row("A", 1, None), row("B", 5, 0.05)]})
    assert "| x (folds5) | A | 0.900 | 0.800 | 0.850 | 0.900 | 0.800 | 0.850 | 1.000 | 1 |" in text
    assert (
        "| x (folds5) | B | 0.900 ± 0.050 | 0.800 ± 0.050 | 0.850 ± 0.050 | 0.900 ± 0.050 | 0.800 ± 0.050 | 0.850 ± 0.050 | "
        "1.000 ± 0.050 | 5 |" in text
    )
    assert "| x (folds5) | A | 0.840 | 0.840 | 12 | 1 / 0 / 2 | `m(a=1)`; `m(a=2)` |" in text
    assert text.endswith("    python -m x   # 12 s")


@pytest.fixture
def fake_registry(monkeypatch, tmp_path):
    """Two sections of a fake module (one built, one hand-written) and an empty results folder."""
    module = types.ModuleType("fake_sections")
    module.calls = []

    def build_one():
        module.calls.append("one")
        return {"value": 0.5}

    module.build_one = build_one
    module.render_one = lambda data: f"## One\n\nvalue {data['value']:.2f}\n"
    monkeypatch.setitem(sys.modules, "fake_sections", module)
    monkeypatch.setattr(
        make_results,
        "SECTIONS",
        {
            "one": make_results.Section("fake_sections:build_one", "fake_sections:render_one"),
            "log": make_results.Section(None, make_results.TEXT_RENDERER),
        },
    )
    return module, tmp_path / "results", tmp_path / "RESULTS.md"


def test_section_builds_its_json_then_renders_from_it(fake_registry, capsys):
    module, data_dir, out = fake_registry
    log_md = data_dir.parent / "log.md"
    log_md.write_text("## Research log\n\n- a note\n", encoding="utf-8")
    args = ["--data-dir", str(data_dir), "--out", str(out)]
    assert make_results.main(["--section", "log", "--text", str(log_md), *args]) == 2  # 'one' has no JSON yet
    assert "one.json: no data for section 'one'" in capsys.readouterr().err
    assert make_results.main(["--section", "one", *args]) == 0 and module.calls == ["one"]
    doc = json.loads((data_dir / "one.json").read_text())
    assert doc["section"] == "one" and doc["data"] == {"value": 0.5}
    assert (
        doc["command"] == "python -m benchmarks.make_results --section one"
        and doc["commit"] == make_results._git("rev-parse", "HEAD")
        and doc["date"]
    )
    assert out.read_text() == (
        make_results.HEADER + "\n<!-- BEGIN one -->\n## One\n\nvalue 0.50\n<!-- END one -->\n\n"
        "<!-- BEGIN log -->\n## Research log\n\n- a note\n<!-- END log -->\n"
    )
    # --render-only measures nothing: the JSON is the source, edited here by hand
    doc["data"]["value"] = 0.25
    (data_dir / "one.json").write_text(json.dumps(doc))
    assert make_results.main(["--render-only", *args]) == 0 and module.calls == ["one"]
    assert "value 0.25" in out.read_text()


def test_migrated_json_renders_with_its_note(fake_registry):
    _, data_dir, _ = fake_registry
    make_results.write_document(
        "one", {"value": 0.5}, "python -m benchmarks.make_results --section one", data_dir, extra={"migrated": MIGRATED}
    )
    block = make_results.render_section("one", make_results.load_document("one", data_dir))
    assert block == (
        "<!-- BEGIN one -->\n## One\n\nvalue 0.50\n\n_Figures carried over from docs/RESULTS.md at commit "
        "af790cd, not rebuilt since; rebuild with `python -m benchmarks.make_results --section one`._\n<!-- END one -->"
    )
    make_results.write_document("one", {"value": 0.5}, "cmd", data_dir)
    assert "carried over" not in make_results.render_section("one", make_results.load_document("one", data_dir))


def test_bad_requests_are_refused_with_their_reason(fake_registry, capsys):
    _, data_dir, out = fake_registry
    args = ["--data-dir", str(data_dir), "--out", str(out)]
    assert make_results.main(["--section", "nope", *args]) == 2
    assert "unknown section 'nope'" in capsys.readouterr().err
    assert make_results.main(args) == 2 and make_results.main(["--render-only", "--section", "one", *args]) == 2
    assert "--render-only" in capsys.readouterr().err
    assert make_results.main(["--section", "log", *args]) == 2
    assert "hand-written: give its markdown with --text" in capsys.readouterr().err
    data_dir.mkdir()
    (data_dir / "one.json").write_text(json.dumps({"section": "two", "data": {}}))
    with pytest.raises(make_results.ResultsError, match="holds section 'two', expected 'one'"):
        make_results.load_data("one", data_dir)
    assert not out.exists()


def test_seed_study_quotes_the_grouping_sections_json(monkeypatch):
    """growl-seeds takes its strongest baseline from the grouping section's data, not from markdown."""
    from benchmarks import results_growl

    def row(setting, method, f23, f1):
        return {"setting": setting, "method": method, "scores": {"T=2/3": {"f1": {"mean": f23}}, "T=1": {"f1": {"mean": f1}}}}

    grouping = {
        "rows": [
            row("salsa_ps (temporal)", "GCFF", 0.88, 0.70),
            row("salsa_ps (temporal)", "REFORM", 0.80, 0.75),
            row("salsa_ps (temporal)", "one-group", 0.99, 0.99),
            row("salsa_ps (temporal)", "GROWL best", 0.95, 0.95),
        ]
    }
    asked = []
    monkeypatch.setattr(results_growl, "load_data", lambda name: asked.append(name) or grouping)
    monkeypatch.setattr(results_growl, "SETTINGS", [("salsa_ps", "temporal", None, "head")])
    monkeypatch.setattr(results_growl, "seed_runs", lambda jobs: [([0.90, 0.92], [0.74, 0.78], 10.0)])
    data = results_growl.seeds_data(log=lambda m: None)
    assert asked == ["grouping"]
    r = data["rows"][0]
    assert r["best_baseline_23"] == {"method": "GCFF", "f1": 0.88} and r["best_baseline_1"] == {"method": "REFORM", "f1": 0.75}
    assert r["beats_both"] is True and r["f1_23"]["values"] == [0.90, 0.92]
    assert (
        "| salsa_ps (temporal) | 0.910 ± 0.014 | 0.760 ± 0.028 | 0.900, 0.920 | 0.880 (GCFF) | 0.750 (REFORM) | yes |"
        in results_growl.seeds_section(data)
    )


def test_run_store_does_not_import_a_section_module():
    """The old circle (growl_seed_runs <-> results_growl) is gone: the store imports only shared pieces."""
    code = "import sys, benchmarks.growl_seed_runs; print(sorted(m for m in sys.modules if m.startswith('benchmarks.results_')))"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=make_results.ROOT)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "['benchmarks.results_common']"


def test_grouping_commands_are_valid():
    assert {m for _, m, _, _ in GROUPING_METHODS} >= {"gcff", "reform", "proximity", "one-group"}
    assert ("salsa_cpp", "cross", "salsa_ps", "head") in SETTINGS
    cmd = command("gcff", {"preset": "cocktail_party"}, None, "salsa_cpp", "cross", "salsa_ps", "head")
    assert cmd == (
        "python -m services.grouper evaluate --method gcff --data ../shared/datasets/salsa_cpp/frames.jsonl "
        "--train ../shared/datasets/salsa_ps/frames.jsonl --protocol cross --set preset=cocktail_party"
    )


def test_facing_alignment_is_one_facing_the_group_centre_and_minus_one_facing_away():
    import math

    from benchmarks.results_copies import facing_alignment
    from common.scene import Frame, Person

    def frame(turn: float) -> Frame:
        # a and b face each other 1 m apart (the centre is between them); c stands alone, facing anywhere
        people = (Person("a", 0.0, 0.0, 0.0 + turn), Person("b", 1.0, 0.0, math.pi + turn), Person("c", 5.0, 5.0, 1.0))
        return Frame("f", people, (("a", "b"),))

    assert abs(facing_alignment([frame(0.0)]) - 1.0) < 1e-9
    assert abs(facing_alignment([frame(math.pi)]) + 1.0) < 1e-9
    assert abs(facing_alignment([frame(math.pi / 2)])) < 1e-9
    assert "cocktail-party-copies" in make_results.SECTIONS
