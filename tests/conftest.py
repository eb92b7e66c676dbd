"""Shared test helpers: where the research-only datasets and fixtures live (``../shared``, read in
place, never copied; located by ``common.paths``), and the ``shared_data`` marker.

A test that reads ``../shared`` carries ``@pytest.mark.shared_data``: it is skipped, with the folder it
looked for, where ``../shared`` is absent (a fresh clone without the research data), runs wherever it is
present (CI), and ``-m "not shared_data"`` leaves it out. :func:`dataset` and :func:`shared_fixture`
refuse to serve a test without the marker, so the marker cannot silently go missing.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from common.paths import SHARED_ENV, datasets_dir, fixtures_dir

SHARED_MARK = "shared_data"
DATASETS = datasets_dir()
FIXTURES = fixtures_dir()

_running: list[pytest.Item] = []  # the test being set up, run or torn down (one at a time)


def shared_missing_reason() -> str | None:
    """Why the shared data cannot be read here, or ``None`` when its folders are present."""
    missing = [str(folder) for folder in (DATASETS, FIXTURES) if not folder.is_dir()]
    if not missing:
        return None
    return f"research-only data not found: {', '.join(missing)} (a checkout sits beside ../shared, or set ${SHARED_ENV})"


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item: pytest.Item) -> None:
    """Remember the test (its fixtures are set up after this) and skip a marked one without ../shared."""
    _running[:] = [item]
    if item.get_closest_marker(SHARED_MARK) is not None:
        reason = shared_missing_reason()
        if reason:
            pytest.skip(reason)


def _require_mark(what: str) -> None:
    item = _running[0] if _running else None
    if item is None or item.get_closest_marker(SHARED_MARK) is None:
        where = item.nodeid if item is not None else "code run at import time"
        pytest.fail(f"{where} reads {what} from ../shared without @pytest.mark.{SHARED_MARK}", pytrace=False)


def dataset(name: str) -> Path:
    """``frames.jsonl`` of the shared dataset ``name``, for a test marked ``shared_data``."""
    _require_mark(f"dataset {name!r}")
    path = DATASETS / name / "frames.jsonl"
    if not path.is_file():
        pytest.fail(f"shared dataset missing: {path} (tests read ../shared/datasets in place)")
    return path


def shared_fixture(name: str) -> Path:
    """The shared fixture ``name`` (a file or folder under ``../shared/fixtures``), for a marked test."""
    _require_mark(f"fixture {name!r}")
    path = FIXTURES / name
    if not path.exists():
        pytest.fail(f"shared fixture missing: {path} (tests read ../shared/fixtures in place)")
    return path
