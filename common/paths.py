"""Where the product finds what it does not carry in its own modules: the bundled models and the
research-only data in ``../shared``.

Every other module asks here, so no file computes paths from ``__file__`` with ``parents[N]`` (which
breaks once the package is installed rather than checked out).

* The shared folder is ``$GROWL_SHARED`` when set, else the first ``shared/`` folder beside the current
  directory or one of its parents (a checkout sits next to ``shared/``), else beside this checkout.
* Datasets can also be moved on their own with ``$GROWL_DATASETS``.
"""

from __future__ import annotations

import os
from pathlib import Path

SHARED_ENV = "GROWL_SHARED"
DATASETS_ENV = "GROWL_DATASETS"


def _checkout_root() -> Path:
    """The folder that holds ``common/`` (the repository root in a checkout, site-packages when installed)."""
    return Path(__file__).resolve().parent.parent


def shared_root() -> Path:
    """The ``shared`` folder with ``datasets/`` and ``fixtures/`` (it may not exist; callers say so)."""
    env = os.environ.get(SHARED_ENV)
    if env:
        return Path(env).expanduser().resolve()
    for base in (Path.cwd(), *Path.cwd().parents, _checkout_root()):
        candidate = base.parent / "shared" if base.name != "shared" else base
        if (candidate / "datasets").is_dir():
            return candidate.resolve()
    return (_checkout_root().parent / "shared").resolve()


def datasets_dir() -> Path:
    """``shared/datasets`` (or ``$GROWL_DATASETS``): one folder per dataset, each with ``frames.jsonl``."""
    env = os.environ.get(DATASETS_ENV)
    return Path(env).expanduser().resolve() if env else shared_root() / "datasets"


def fixtures_dir() -> Path:
    """``shared/fixtures``: real sensor crops used by tests and evaluations."""
    return shared_root() / "fixtures"


def dataset_file(name: str) -> Path:
    """``frames.jsonl`` of the dataset ``name`` in :func:`datasets_dir`."""
    return datasets_dir() / name / "frames.jsonl"
