"""Plots: frame comparison and result summary PNGs are written and decodable; colours match groups."""

import subprocess
import sys
from pathlib import Path

import cv2
import pytest

from services.grouper.plots.drawing import ascii_label, draw_summary, matched_slots, parse_results_table
from tests.conftest import dataset

REPO = Path(__file__).resolve().parents[1]

TABLE = """
| setting | method | P @2/3 | R @2/3 | F1 @2/3 | P @1 | R @1 | F1 @1 | GROWL-compat F1 | runs |
| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |
| a (temporal) | GCFF | 0.9 | 0.8 | 0.850 | 0.7 | 0.6 | 0.650 | 0.9 | 1 |
| a (temporal) | GROWL best | 0.9 | 0.9 | 0.900 ± 0.010 | 0.8 | 0.8 | 0.800 ± 0.020 | 0.9 | 5 |

| setting | method | frame-mean F1 @2/3 |
"""


def test_parse_results_table_reads_means():
    table = parse_results_table(TABLE)
    assert table == {"a (temporal)": {"GCFF": (0.85, 0.65), "GROWL best": (0.9, 0.8)}}
    img = draw_summary(table)
    assert img.ndim == 3 and img.shape[1] == 1100 and (img < 250).any()


def test_matched_slots_give_found_groups_their_true_colour():
    truth = [("a", "b"), ("c", "d", "e")]
    predicted = [("c", "d"), ("x", "y"), ("a", "b")]
    assert matched_slots(truth, predicted) == [1, 2, 0]


@pytest.mark.shared_data
def test_plot_frame_command_writes_png(tmp_path):
    out = tmp_path / "f.png"
    proc = subprocess.run(
        [sys.executable, "-m", "services.grouper", "plot", "frame", "--data", str(dataset("cocktail_party")),
         "--method", "proximity", "--out", str(out)],
        cwd=REPO, capture_output=True, text=True, timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    img = cv2.imread(str(out))
    assert img is not None and img.shape[0] > 400 and img.shape[1] > 900


@pytest.mark.shared_data
def test_plot_rejects_unknown_frame(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "services.grouper", "plot", "frame", "--data", str(dataset("cocktail_party")),
         "--frame", "nope", "--out", str(tmp_path / "f.png")],
        cwd=REPO, capture_output=True, text=True, timeout=60,
    )
    assert proc.returncode == 2 and "nope" in proc.stderr


def test_labels_are_spelled_in_ascii_for_the_hershey_font():
    assert ascii_label("GCFF, fixed 70 cm / 30000 cm²") == "GCFF, fixed 70 cm / 30000 cm2"
    assert ascii_label("SALSA → coffeebreak, 0.8 ± 0.1") == "SALSA -> coffeebreak, 0.8 +- 0.1"
    assert ascii_label("café") == "caf?"
