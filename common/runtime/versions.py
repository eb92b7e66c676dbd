"""Versions of the software a service runs, for its info payload (read from package metadata,
so nothing heavy is imported just to report it)."""

from __future__ import annotations

import platform
from importlib import metadata

PACKAGES = ("growl-groups", "eclipse-zenoh", "numpy", "msgpack", "torch", "opencv-python-headless")


def software_versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out
