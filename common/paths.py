"""Where the product finds what it does not carry in its own modules: the bundled models and the
research-only data in ``../shared``.

Every other module asks here, so no file computes paths from ``__file__`` with ``parents[N]`` (which
breaks once the package is installed rather than checked out).

* Bundled models are package data of the ``models`` package (``models/<kind>/``), found through
  :mod:`importlib.resources`, so they are where the code is: in the checkout, or in site-packages
  after ``pip install .``.
* The shared folder is ``$GROWL_SHARED`` when set, else the first ``shared/`` folder beside the current
  directory or one of its parents (a checkout sits next to ``shared/``), else beside this checkout.
* Datasets can also be moved on their own with ``$GROWL_DATASETS``.
* Records that outlive the machine (model manifests, result files) store paths through
  :func:`portable_path`, never as absolute paths of the machine that wrote them.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from importlib import resources
from pathlib import Path

SHARED_ENV = "GROWL_SHARED"
DATASETS_ENV = "GROWL_DATASETS"
MODEL_KINDS = ("growl", "orientation")


def _checkout_root() -> Path:
    """The folder that holds ``common/`` (the repository root in a checkout, site-packages when installed)."""
    return Path(__file__).resolve().parent.parent


def code_root() -> Path:
    """The folder to put on ``PYTHONPATH`` so that ``python -m services...`` imports this copy of the code
    (the repository root in a checkout, site-packages when installed)."""
    return _checkout_root()


def bundled_model_dir(kind: str) -> Path:
    """The folder of the bundled model ``kind`` (``growl`` or ``orientation``), shipped as package data
    of the ``models`` package. Whether the files are there is for the loader to say, with the file it
    looked for."""
    if kind not in MODEL_KINDS:
        raise ValueError(f"unknown bundled model kind {kind!r} (known: {', '.join(MODEL_KINDS)})")
    try:
        package = resources.files("models")
    except ModuleNotFoundError:
        raise ModuleNotFoundError(
            "the 'models' package (bundled models) is not importable: install the project (pip install .)"
        ) from None
    return Path(str(package / kind))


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


def portable_path(path: str | Path) -> str:
    """``path`` as a record may keep it: relative, never naming this machine's folders.

    Under the shared folder -> ``../shared/...`` (where a checkout finds it); under the code root or the
    current directory -> relative to it; under the temporary folder -> ``$TMPDIR/...``; under the home
    folder -> ``~/...``; anything else keeps only its name. Relative paths are returned as given.
    """
    p = Path(path)
    if not p.is_absolute():
        return p.as_posix()
    p = p.resolve()
    bases = (
        (shared_root(), "../shared"),
        (_checkout_root(), ""),
        (Path.cwd().resolve(), ""),
        (Path(tempfile.gettempdir()).resolve(), "$TMPDIR"),
        (Path.home().resolve(), "~"),
    )
    for base, label in bases:
        if p == base or base in p.parents:
            rel = p.relative_to(base).as_posix()
            if not label:
                return rel
            return label if rel == "." else f"{label}/{rel}"
    return p.name


def portable_command(argv: Sequence[str]) -> str:
    """A command line for a record: each absolute path argument (also in ``--opt=PATH``) through
    :func:`portable_path`."""
    words = []
    for word in argv:
        option, eq, value = word.partition("=")
        if eq and option.startswith("-") and os.path.isabs(value):
            words.append(f"{option}={portable_path(value)}")
        elif os.path.isabs(word):
            words.append(portable_path(word))
        else:
            words.append(word)
    return " ".join(words)
