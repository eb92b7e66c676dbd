"""No service imports another service's modules.

The detector, orientation and grouper services and the sources are deployed, restarted and replaced
one at a time, so each may import only itself and ``common/`` (where shared types such as the
detection and the messages live). ``services/pipeline`` is the composition layer above them and may
import them all; no service imports it. Every ``import`` is read from the source with ``ast``,
including imports inside functions, so a lazy import cannot hide a dependency.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SERVICES = ("detector", "orientation", "grouper", "sources", "ros_bridge")


def imported_modules(path: Path, package: str) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in ``path``; ``package`` (the module's own
    package, dotted) resolves relative imports."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    out: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.extend((node.lineno, alias.name) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            out.append((node.lineno, module))
            # ``from services import grouper`` names a service package, not only ``services``
            out.extend((node.lineno, f"{module}.{alias.name}") for alias in node.names if module == "services")
    return out


def foreign_service_imports(service_dir: Path, root: Path = ROOT) -> list[str]:
    """Imports in ``service_dir`` (a package under ``root``) of any ``services.<other>`` package
    (other services, and the ``services.pipeline`` layer above them), as ``path:line: module``."""
    own = service_dir.name
    problems = []
    for path in sorted(service_dir.rglob("*.py")):
        rel = path.relative_to(root)
        package = ".".join(rel.with_suffix("").parts[:-1])
        for line, module in imported_modules(path, package):
            parts = module.split(".")
            if len(parts) >= 2 and parts[0] == "services" and parts[1] != own:
                problems.append(f"{rel}:{line}: {module}")
    return problems


@pytest.mark.parametrize("service", SERVICES)
def test_a_service_imports_no_other_service(service):
    service_dir = ROOT / "services" / service
    assert service_dir.is_dir(), f"{service_dir} is missing"
    assert any(service_dir.rglob("*.py")), f"no Python modules under {service_dir}"
    problems = foreign_service_imports(service_dir)
    assert not problems, "imports of another service's modules (move shared types to common/):\n" + "\n".join(problems)


def test_the_check_sees_absolute_relative_and_lazy_imports(tmp_path):
    """The checker itself: each way of importing another service is caught, own imports are not."""
    pkg = tmp_path / "services" / "orientation"
    pkg.mkdir(parents=True)
    (pkg / "a.py").write_text(
        "import services.grouper.methods\n"
        "from services.detector.backends.base import DetectorBackend\n"
        "from services import pipeline\n"
        "from services.orientation.step import orient_and_place\n"
        "from . import placement\n"
        "def f():\n    from ..grouper import estimator\n",
        encoding="utf-8",
    )
    found = foreign_service_imports(pkg, root=tmp_path)
    modules = sorted(p.split(": ", 1)[1] for p in found)
    assert modules == ["services.detector.backends.base", "services.grouper", "services.grouper.methods", "services.pipeline"]
