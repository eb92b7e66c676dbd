"""The temporal-grouping section renders from its data alone, targets included."""

from benchmarks.results_temporal import temporal_section


def scores(f):
    stat = {"mean": f, "std": 0.01}
    return {t: dict.fromkeys(("precision", "recall", "f1"), stat) for t in ("T=2/3", "T=1")}


def _row(setting, method, single, temporal):
    return {
        "setting": setting,
        "method": method,
        "runs": 5,
        "single": scores(single),
        "temporal": scores(temporal),
        "memories": [0.5, 0.0, 0.7, 0.5, 0.6],
        "filtered": "link probabilities",
        "per_run_f1_23": [[single, temporal]] * 5,
        "command": f"python -m services.grouper evaluate --method x --data {setting} --temporal",
        "seconds": 12.0,
    }


def test_section_renders_rows_and_targets():
    data = {
        "seeds": 1,
        "rows": [
            _row("cocktail_party (folds5)", "GROWL best", 0.84, 0.86),
            _row("coffeebreak (folds5)", "GROWL best", 0.82, 0.81),
            _row("coffeebreak (folds5)", "GCFF", 0.87, 0.86),
        ],
    }
    text = temporal_section(data)
    assert "| cocktail_party (folds5) | GROWL best | temporal, exponential | 0.860 ± 0.010 |" in text  # a version-1 row
    assert "| 0.5, 0, 0.7, 0.5, 0.6 | 5 |" in text
    assert "0.860 against 0.840: **met**" in text and "DANTE's 0.883 not passed" in text
    assert "**not met**: loses on coffeebreak (folds5) at T=2/3 (0.810 against 0.820)" in text
    assert "--temporal   # 12 s" in text


def test_a_row_with_the_switching_filter_shows_the_exponential_one_beside_it():
    row = _row("cocktail_party (folds5)", "GROWL best", 0.84, 0.85)
    row["filter"] = "switching"
    row["alternatives"] = {"exponential": {"scores": scores(0.87), "memories": [0.5, 0.4, 0.2, 0, 0]}}
    text = temporal_section({"seeds": 1, "rows": [row]})
    assert "| cocktail_party (folds5) | GROWL best | temporal, switching | 0.850 ± 0.010 |" in text
    assert "| cocktail_party (folds5) | GROWL best | temporal, exponential | 0.870 ± 0.010 |" in text
    assert "| 0.5, 0.4, 0.2, 0, 0 | 5 |" in text
    # the targets judge the default filter
    assert "0.850 against 0.840: **met**" in text


def test_a_row_with_per_frame_scores_gets_its_paired_interval():
    import pytest

    from services.grouper.evaluation import temporal_difference

    # one run, 20 test frames: the temporal mode recovers 4 frames the single frame missed
    single = [[1.0, 1.0]] * 16 + [[0.0, 0.0]] * 4
    temporal = [[1.0, 1.0]] * 20
    run = {
        "temporal": {
            "stream_lengths": [12, 8],
            "per_frame": {t: {"single": single, "temporal": temporal} for t in ("T=2/3", "T=1")},
        }
    }
    diff = temporal_difference([run])
    assert diff["T=2/3"]["difference"] == pytest.approx(0.2)
    assert 0 <= diff["T=2/3"]["low"] <= 0.2 <= diff["T=2/3"]["high"]
    row = _row("coffeebreak (folds5)", "GROWL best", 0.80, 0.81)
    row["difference"] = {
        "T=2/3": {"difference": 0.01, "low": -0.02, "high": 0.04},
        "T=1": {"difference": -0.03, "low": -0.05, "high": -0.01},
    }
    text = temporal_section({"seeds": 1, "rows": [row]})
    assert (
        "| coffeebreak (folds5) | GROWL best | +0.010 (-0.020 to +0.040) | not sure | -0.030 (-0.050 to -0.010) | loss |" in text
    )
    lost = _row("coffeebreak (folds5)", "GROWL best", 0.82, 0.81)
    lost["difference"] = row["difference"]
    assert "(0.810 against 0.820; difference -0.030, 95 % interval -0.050 to -0.010)" in temporal_section(
        {"seeds": 1, "rows": [lost]}
    )
