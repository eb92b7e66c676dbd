"""Plots: frame comparison and result summary PNGs are written and decodable; colours match groups."""

import json
import subprocess
import sys
from pathlib import Path

import cv2
import pytest

from services.grouper.plots.drawing import ascii_label, draw_summary, matched_slots
from services.grouper.plots.summary_table import SummaryDataError, f1_table, read_f1_table
from tests.conftest import dataset

REPO = Path(__file__).resolve().parents[1]


def _row(setting: str, method: str, f23: float, f1: float, std: float | None) -> dict:
    return {
        "setting": setting,
        "method": method,
        "scores": {"T=2/3": {"f1": {"mean": f23, "std": std}}, "T=1": {"f1": {"mean": f1, "std": std}}},
    }


GROUPING_DOC = {
    "section": "grouping",
    "command": "python -m benchmarks.make_results --section grouping",
    "commit": "x",
    "date": "d",
    "data": {
        "rows": [
            _row("a (temporal)", "GCFF", 0.85, 0.65, None),
            _row("a (temporal)", "GROWL best", 0.9, 0.8, 0.01),
            _row("b (folds5)", "GCFF", 0.7, 0.5, 0.1),
        ]
    },
}


def test_summary_table_is_read_from_the_grouping_json(tmp_path):
    path = tmp_path / "grouping.json"
    path.write_text(json.dumps(GROUPING_DOC), encoding="utf-8")
    table = read_f1_table(path)
    assert table == {"a (temporal)": {"GCFF": (0.85, 0.65), "GROWL best": (0.9, 0.8)}, "b (folds5)": {"GCFF": (0.7, 0.5)}}
    img = draw_summary(table)
    assert img.ndim == 3 and img.shape[1] == 1100 and (img < 250).any()


def test_summary_table_names_what_is_wrong(tmp_path):
    with pytest.raises(SummaryDataError, match="row 0 lacks"):
        f1_table({"rows": [{"setting": "a", "method": "m", "scores": {"T=2/3": {}}}]})
    wrong = tmp_path / "growl.json"
    wrong.write_text(json.dumps({**GROUPING_DOC, "section": "growl"}), encoding="utf-8")
    with pytest.raises(SummaryDataError, match="'growl', not 'grouping'"):
        read_f1_table(wrong)
    markdown = tmp_path / "RESULTS.md"
    markdown.write_text("| setting | method | P @2/3 |\n", encoding="utf-8")
    with pytest.raises(SummaryDataError, match="not valid JSON"):
        read_f1_table(markdown)


def test_plot_summary_command_draws_the_json(tmp_path):
    path = tmp_path / "grouping.json"
    path.write_text(json.dumps(GROUPING_DOC), encoding="utf-8")
    out = tmp_path / "f1.png"
    proc = subprocess.run(
        [sys.executable, "-m", "services.grouper", "plot", "summary", "--results", str(path), "--out", str(out)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    img = cv2.imread(str(out))
    assert img is not None and (img == draw_summary(read_f1_table(path))).all()
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "services.grouper",
            "plot",
            "summary",
            "--results",
            str(tmp_path / "nope.json"),
            "--out",
            str(out),
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2 and "nope.json: no such file" in proc.stderr


def test_committed_summary_figure_is_drawn_from_the_committed_grouping_json():
    committed = cv2.imread(str(REPO / "docs" / "figures" / "grouping_f1.png"))
    assert committed is not None
    assert (committed == draw_summary(read_f1_table(REPO / "benchmarks" / "results" / "grouping.json"))).all()


def test_matched_slots_give_found_groups_their_true_colour():
    truth = [("a", "b"), ("c", "d", "e")]
    predicted = [("c", "d"), ("x", "y"), ("a", "b")]
    assert matched_slots(truth, predicted) == [1, 2, 0]


@pytest.mark.shared_data
def test_plot_frame_command_writes_png(tmp_path):
    out = tmp_path / "f.png"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "services.grouper",
            "plot",
            "frame",
            "--data",
            str(dataset("cocktail_party")),
            "--method",
            "proximity",
            "--out",
            str(out),
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    img = cv2.imread(str(out))
    assert img is not None and img.shape[0] > 400 and img.shape[1] > 900


@pytest.mark.shared_data
def test_plot_rejects_unknown_frame(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "services.grouper",
            "plot",
            "frame",
            "--data",
            str(dataset("cocktail_party")),
            "--frame",
            "nope",
            "--out",
            str(tmp_path / "f.png"),
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2 and "nope" in proc.stderr


def test_labels_are_spelled_in_ascii_for_the_hershey_font():
    assert ascii_label("GCFF, fixed 70 cm / 30000 cm²") == "GCFF, fixed 70 cm / 30000 cm2"
    assert ascii_label("SALSA → coffeebreak, 0.8 ± 0.1") == "SALSA -> coffeebreak, 0.8 +- 0.1"
    assert ascii_label("café") == "caf?"
