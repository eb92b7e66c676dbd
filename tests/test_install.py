"""The project works installed, not only checked out: ``pip install`` (not editable) into a fresh
virtual environment, then ``python -m services.grouper predict --method growl`` run from another
folder groups people with the bundled model, which must have travelled as package data.

To stay offline and fast, the fresh environment reuses the dependencies of the environment running
the tests (a ``.pth`` file naming its site-packages; ``.pth`` files there, such as an editable
install's finder, are not run from it), and only this project is built and installed, from a copy of
its sources so the checkout is left untouched.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import site
import subprocess
import sys
import tomllib
import venv
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

# a face-to-face pair with a loner 8 m away, and three people facing their common centre with a loner
SCENES = [
    {
        "frame": "pair",
        "people": [
            {"id": "a", "x": 0.0, "y": 0.0, "theta": 0.0},
            {"id": "b", "x": 1.0, "y": 0.0, "theta": math.pi - 1e-6},
            {"id": "c", "x": 6.0, "y": 6.0, "theta": 1.0},
        ],
        "groups": [],
    },
    {
        "frame": "triad",
        "people": [
            *(
                {"id": f"t{k}", "x": 0.7 * math.cos(a), "y": 0.7 * math.sin(a), "theta": math.atan2(-math.sin(a), -math.cos(a))}
                for k, a in enumerate((0.0, 2.1, 4.2))
            ),
            {"id": "far", "x": -7.0, "y": 5.0, "theta": 0.0},
        ],
        "groups": [],
    },
]
EXPECTED = {"pair": [["a", "b"]], "triad": [["t0", "t1", "t2"]]}


def _copy_sources(dest: Path) -> None:
    """``pyproject.toml`` and the packages it installs (its ``packages.find`` include patterns)."""
    pyproject = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))
    tops = sorted({p.rstrip("*").split(".")[0] for p in pyproject["tool"]["setuptools"]["packages"]["find"]["include"]})
    dest.mkdir()
    shutil.copy2(REPO / "pyproject.toml", dest / "pyproject.toml")
    for top in tops:
        shutil.copytree(REPO / top, dest / top, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))


def _run(args: list[str], cwd: Path, timeout: float) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    proc = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, f"{' '.join(args)} failed ({proc.returncode}):\n{proc.stdout[-2000:]}\n{proc.stderr[-3000:]}"
    return proc


@pytest.mark.slow
def test_installed_copy_predicts_with_the_bundled_model_from_another_folder(tmp_path: Path) -> None:
    src, env_dir, work = tmp_path / "src", tmp_path / "venv", tmp_path / "elsewhere"
    _copy_sources(src)
    venv.EnvBuilder(with_pip=False).create(env_dir)
    python = env_dir / "bin" / "python"
    new_site = Path(
        _run([str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"], tmp_path, 60).stdout.strip()
    )
    (new_site / "_reuse_test_dependencies.pth").write_text("\n".join(site.getsitepackages()) + "\n", encoding="utf-8")
    _run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(python),
            "install",
            "--quiet",
            "--no-deps",
            "--no-build-isolation",
            "--no-index",
            str(src),
        ],
        tmp_path,
        180,
    )
    shutil.rmtree(src)  # nothing may still be read from the copied sources

    work.mkdir()
    where = _run(
        [
            str(python),
            "-c",
            "import services, models; from common.paths import bundled_model_dir; "
            "from services.grouper.growl.checkpoint import DEFAULT_MODEL; "
            "print(services.__file__); print(models.__file__); print(DEFAULT_MODEL)",
        ],
        work,
        60,
    ).stdout.split()
    for path in where:
        assert Path(path).resolve().is_relative_to(new_site.resolve()), f"{path} is not the installed copy in {new_site}"
    assert Path(where[2]).is_file(), "the bundled GROWL model was not installed as package data"

    data, out = work / "scenes.jsonl", work / "grouped.jsonl"
    data.write_text("".join(json.dumps(s) + "\n" for s in SCENES), encoding="utf-8")
    _run(
        [str(python), "-m", "services.grouper", "predict", "--method", "growl", "--data", data.name, "--out", out.name], work, 120
    )
    lines = [json.loads(line) for line in out.read_text(encoding="utf-8").splitlines()]
    assert [line["frame"] for line in lines] == [s["frame"] for s in SCENES]
    for line, scene in zip(lines, SCENES):
        assert [p["id"] for p in line["people"]] == [p["id"] for p in scene["people"]]
        assert sorted(sorted(g) for g in line["groups"]) == EXPECTED[line["frame"]], line
