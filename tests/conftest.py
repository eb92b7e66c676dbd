"""Shared test helpers: where the research-only datasets live (read in place, never copied)."""

from pathlib import Path

import pytest

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
DATASETS = SHARED / "datasets"
FIXTURES = SHARED / "fixtures"


def dataset(name: str) -> Path:
    path = DATASETS / name / "frames.jsonl"
    if not path.is_file():
        pytest.fail(f"shared dataset missing: {path} (tests read ../shared/datasets in place)")
    return path
