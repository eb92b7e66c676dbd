"""GROWL model files: one ``torch.save`` dict with the configuration, threshold and weights.

Loaded with ``weights_only=True`` (tensors and plain Python values only), so a model file cannot run
code. The sha256 of the file's bytes identifies a model in manifests and service replies.
"""

from __future__ import annotations

import hashlib
import io
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from common.paths import bundled_model_dir
from services.grouper.growl.config import GrowlConfig
from services.grouper.growl.inference import build_net
from services.grouper.growl.model import GROWLNet

FORMAT = "growl-model-v1"
DEFAULT_MODEL = bundled_model_dir("growl") / "default.pt"
DEFAULT_MANIFEST = DEFAULT_MODEL.with_suffix(".json")


@dataclass
class LoadedModel:
    net: GROWLNet
    config: GrowlConfig
    threshold: float
    sha256: str
    meta: dict[str, Any]


def to_bytes(net: GROWLNet, config: GrowlConfig, threshold: float, meta: dict[str, Any] | None = None) -> bytes:
    payload = {
        "format": FORMAT,
        "config": config.to_dict(),
        "threshold": float(threshold),
        "meta": dict(meta or {}),
        "state_dict": {k: v.detach().clone() for k, v in net.state_dict().items()},
    }
    buf = io.BytesIO()
    torch.save(payload, buf)
    return buf.getvalue()


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def sha256_file(path: str | Path) -> str:
    return sha256_bytes(Path(path).read_bytes())


def save(path: str | Path, net: GROWLNet, config: GrowlConfig, threshold: float, meta: dict[str, Any] | None = None) -> str:
    """Write a model file; returns its sha256."""
    data = to_bytes(net, config, threshold, meta)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    return sha256_bytes(data)


def load(path: str | Path) -> LoadedModel:
    """Read a model file; ``ValueError`` says what is wrong with it."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"GROWL model file not found: {path}")
    data = path.read_bytes()
    try:
        payload = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for corrupt files
        raise ValueError(f"{path}: not a readable GROWL model file ({type(exc).__name__}: {exc})") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise ValueError(f"{path}: not a GROWL model file (expected format '{FORMAT}')")
    config = GrowlConfig.from_dict(payload["config"])
    net = build_net(config)
    try:
        net.load_state_dict(payload["state_dict"])
    except RuntimeError as exc:
        raise ValueError(f"{path}: weights do not match the configuration ({exc})") from None
    net.eval()
    return LoadedModel(net, config, float(payload["threshold"]), sha256_bytes(data), dict(payload.get("meta", {})))
