"""docs/RESULTS.md generation: sections are replaced in place, others kept, new ones appended."""

import sys
import types

from benchmarks import make_results
from benchmarks.results_grouping import GROUPING_METHODS, SETTINGS, command


def test_replace_section_keeps_the_others():
    text = "# R\n\n<!-- BEGIN a -->\nold a\n<!-- END a -->\n\nmiddle\n\n<!-- BEGIN b -->\nold b\n<!-- END b -->\n"
    out = make_results.replace_section(text, "a", "new a\nline 2")
    assert "new a\nline 2" in out and "old a" not in out and "old b" in out and "middle" in out
    out = make_results.replace_section(out, "c", "fresh")
    assert out.rstrip().endswith("<!-- BEGIN c -->\nfresh\n<!-- END c -->")
    assert make_results.replace_section(out, "c", "again").count("<!-- BEGIN c -->") == 1


def test_main_regenerates_only_the_named_section(tmp_path, monkeypatch, capsys):
    module = types.ModuleType("fake_sections")
    module.one = lambda: "ONE v2"
    module.two = lambda: "TWO v2"
    monkeypatch.setitem(sys.modules, "fake_sections", module)
    monkeypatch.setattr(make_results, "SECTIONS", {"one": "fake_sections:one", "two": "fake_sections:two"})
    out = tmp_path / "RESULTS.md"
    out.write_text("# R\n\n<!-- BEGIN one -->\nONE v1\n<!-- END one -->\n\n<!-- BEGIN two -->\nTWO v1\n<!-- END two -->\n")
    assert make_results.main(["--section", "two", "--out", str(out)]) == 0
    text = out.read_text()
    assert "ONE v1" in text and "TWO v2" in text and "TWO v1" not in text
    assert make_results.main(["--section", "nope", "--out", str(out)]) == 2
    assert "unknown section 'nope'" in capsys.readouterr().err


def test_grouping_section_is_registered_and_commands_are_valid():
    assert make_results.SECTIONS["grouping"] == "benchmarks.results_grouping:grouping_section"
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
