"""``OrientationModel``: the trained biternion network behind a numpy interface.

``OrientationModel.load()`` loads the bundled model (``models/orientation/``: weights +
manifest); ``.predict(depth_mm, boxes)`` returns one ray-relative orientation (radians, NICR
convention, see ``common.camera``) per box.
"""

from __future__ import annotations

import hashlib
import json
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from common.paths import bundled_model_dir, portable_command
from services.orientation.network import BiternionEnsemble, BiternionNet, angle
from services.orientation.preprocess import CROP_SIZE, crop_depth, net_input

DEFAULT_MODEL_DIR = bundled_model_dir("orientation")
WEIGHTS_NAME = "biternion.pt"
ONNX_NAME = "biternion.onnx"
MANIFEST_NAME = "manifest.json"
RUNTIMES = ("torch", "cv2")


def export_onnx(model: BiternionNet | BiternionEnsemble, path: str | Path) -> None:
    """Write ``model`` as ONNX (opset 17, dynamic batch) for the torch-free ``cv2`` runtime.
    Needs the ``onnx`` package (test extra) at export time only."""
    model = model.eval()
    torch.onnx.export(
        model,
        (torch.zeros(1, 2, *CROP_SIZE),),
        str(path),
        input_names=["depth"],
        output_names=["biternion"],
        dynamic_axes={"depth": {0: "n"}, "biternion": {0: "n"}},
        opset_version=17,
        dynamo=False,
    )


def export_onnx_beside(model: BiternionNet | BiternionEnsemble, out_dir: Path) -> dict[str, Any] | None:
    """Export ``model`` as ``out_dir / ONNX_NAME`` and describe it for a manifest; ``None`` (and a note
    on stderr) when the ``onnx`` package, needed only to export, is not installed."""
    try:
        import onnx  # noqa: F401  (export only; cv2.dnn reads the file at run time)
    except ImportError:
        print("onnx package not installed: no ONNX export (runtime 'cv2' unavailable)", file=sys.stderr)
        return None
    path = Path(out_dir) / ONNX_NAME
    with warnings.catch_warnings():  # the exporter's tracer warnings say nothing about this small net
        warnings.simplefilter("ignore")
        export_onnx(model, path)
    return {
        "file": ONNX_NAME,
        "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
        "bytes": path.stat().st_size,
        "exported_from": "fp16 weights, evaluated in fp32",
    }


def save_half_weights(model: torch.nn.Module, out_dir: Path) -> Path:
    """Write ``model``'s weights in fp16 as ``out_dir / WEIGHTS_NAME`` (the bundled format: half the
    bytes, no measurable accuracy cost) and return the path."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / WEIGHTS_NAME
    torch.save({k: (v.half() if v.is_floating_point() else v) for k, v in model.state_dict().items()}, path)
    return path


def model_files_manifest(model: BiternionNet | BiternionEnsemble, out_dir: Path, command: str) -> dict[str, Any]:
    """Export the loaded ``model`` (read back from the fp16 weights in ``out_dir``) as ONNX beside them,
    and the manifest fields that describe the two files and the ``python -m services.orientation
    COMMAND ...`` line that made them (its paths made relative: ``common.paths.portable_command``)."""
    weights = Path(out_dir) / WEIGHTS_NAME
    onnx_info = export_onnx_beside(model, out_dir)
    args = sys.argv[2:] if sys.argv[1:2] == [command] else sys.argv[1:]
    return {
        "model": "biternion-cnn",
        "onnx": ONNX_NAME if onnx_info else None,
        "onnx_export": onnx_info,
        "weights": WEIGHTS_NAME,
        "sha256": hashlib.sha256(weights.read_bytes()).hexdigest(),
        "bytes": weights.stat().st_size,
        "made_by": f"python -m services.orientation {command} " + portable_command(args),
    }


def build_network(recipe: dict[str, Any]) -> BiternionNet | BiternionEnsemble:
    """The untrained network a manifest's recipe describes: one ``BiternionNet`` (``width``,
    ``hidden``), or a ``BiternionEnsemble`` of ``members`` of them."""
    width, hidden = int(recipe.get("width", 16)), int(recipe.get("hidden", 128))
    members = int(recipe.get("members", 1))
    return BiternionNet(width=width, hidden=hidden) if members == 1 else BiternionEnsemble(members, width=width, hidden=hidden)


class _Cv2Net:
    """The ONNX export run by ``cv2.dnn`` (no torch needed at run time): numpy in, numpy out."""

    def __init__(self, path: Path) -> None:
        import cv2

        try:
            self.net = cv2.dnn.readNetFromONNX(str(path))
        except cv2.error as exc:
            raise ValueError(f"{path}: cv2.dnn cannot read it ({str(exc).strip().splitlines()[-1]})") from None

    def __call__(self, x: np.ndarray) -> np.ndarray:
        self.net.setInput(np.ascontiguousarray(x, dtype=np.float32))
        return np.asarray(self.net.forward(), dtype=np.float64).reshape(len(x), 2)


class OrientationModel:
    """Body orientation from depth crops.

    Attributes:
        model_id: "biternion-cnn@<first 12 hex of sha256>".
        sha256: of the weights file.
        flip_tta: average the prediction with that of the mirrored crop (chosen at training time
            on synthetic validation data, recorded in the manifest).
        crop_mode: how boxes are resampled to crops ("stretch" or "aspect", from the manifest).
    """

    def __init__(
        self,
        model: BiternionNet | BiternionEnsemble,
        sha256: str,
        flip_tta: bool = False,
        manifest: dict | None = None,
        cv2_net: _Cv2Net | None = None,
    ) -> None:
        self.model = model.eval()
        self.cv2_net = cv2_net
        self.runtime = "cv2" if cv2_net is not None else "torch"
        self.crop_mode = str((manifest or {}).get("data", {}).get("crop_mode", "stretch"))
        self.sha256 = sha256
        self.model_id = f"biternion-cnn@{sha256[:12]}"
        self.flip_tta = bool(flip_tta)
        self.manifest = manifest or {}

    @classmethod
    def load(cls, path: str | None = None, manifest: dict[str, Any] | None = None, runtime: str = "torch") -> OrientationModel:
        """Load weights from ``path`` (a folder with a manifest, or a weights file); ``None`` =
        the bundled default. ``runtime="cv2"`` runs the ONNX export beside the weights through
        ``cv2.dnn`` instead of torch. ``FileNotFoundError``/``ValueError`` say what is missing or
        broken."""
        if runtime not in RUNTIMES:
            raise ValueError(f"orientation runtime must be one of {RUNTIMES}, got {runtime!r}")
        p = DEFAULT_MODEL_DIR if path is None else Path(path)
        if p.is_dir():
            mpath = p / MANIFEST_NAME
            if not mpath.is_file():
                raise FileNotFoundError(f"{p}: no {MANIFEST_NAME} (train one with 'python -m services.orientation train')")
            try:
                manifest = json.loads(mpath.read_text())
            except json.JSONDecodeError as exc:
                raise ValueError(f"{mpath}: not valid JSON ({exc})") from None
            weights = p / str(manifest.get("weights", WEIGHTS_NAME))
        else:
            weights = p
            if manifest is None and (p.parent / MANIFEST_NAME).is_file():
                manifest = json.loads((p.parent / MANIFEST_NAME).read_text())
        if not weights.is_file():
            raise FileNotFoundError(f"orientation weights not found: {weights}")
        blob = weights.read_bytes()
        sha = hashlib.sha256(blob).hexdigest()
        manifest = manifest or {}
        if manifest.get("sha256") and manifest["sha256"] != sha and weights.name == manifest.get("weights"):
            raise ValueError(f"{weights}: sha256 {sha[:12]}... does not match the manifest's {manifest['sha256'][:12]}...")
        recipe = manifest.get("recipe", {})
        model = build_network(recipe)
        try:
            state = torch.load(weights, map_location="cpu", weights_only=True)
            model.load_state_dict({k: v.float() if v.is_floating_point() else v for k, v in state.items()})
        except Exception as exc:  # corrupt or foreign file: one clear line
            raise ValueError(f"{weights}: not a biternion-cnn state dict ({exc})") from None
        flip = bool(manifest.get("inference", {}).get("flip_tta", False))
        cv2_net = None
        if runtime == "cv2":
            onnx_path = weights.parent / str(manifest.get("onnx") or ONNX_NAME)
            if not onnx_path.is_file():
                raise FileNotFoundError(f"runtime 'cv2' needs the ONNX export {onnx_path}")
            cv2_net = _Cv2Net(onnx_path)
        return cls(model, sha, flip, manifest, cv2_net)

    def predict_crops(self, crops_mm: np.ndarray, flip_tta: bool | None = None) -> np.ndarray:
        """Ray-relative angles (n,) radians for uint16 crops (n, 126, 48) in mm."""
        crops_mm = np.asarray(crops_mm)
        if crops_mm.ndim != 3 or crops_mm.shape[1:] != CROP_SIZE:
            raise ValueError(f"crops must have shape (n, {CROP_SIZE[0]}, {CROP_SIZE[1]}), got {crops_mm.shape}")
        tta = self.flip_tta if flip_tta is None else flip_tta
        if self.cv2_net is not None:
            out = []
            for s in range(0, len(crops_mm), 256):
                x = net_input(crops_mm[s : s + 256])
                if tta:
                    both = self.cv2_net(np.concatenate([x, x[..., ::-1]]))
                    b = both[: len(x)] + both[len(x) :] * np.array([1.0, -1.0])
                else:
                    b = self.cv2_net(x)
                out.append(np.arctan2(b[:, 1], b[:, 0]))
            return np.concatenate(out) if out else np.zeros(0)
        out = []
        with torch.inference_mode():
            for s in range(0, len(crops_mm), 256):
                xt = torch.from_numpy(net_input(crops_mm[s : s + 256]))
                if tta:  # crops and their mirror images in one batch; mirror back: phi -> -phi
                    both_t = self.model(torch.cat([xt, torch.flip(xt, dims=[3])]))
                    bt = both_t[: len(xt)] + both_t[len(xt) :] * torch.tensor([1.0, -1.0])
                else:
                    bt = self.model(xt)
                out.append(angle(bt).numpy().astype(np.float64))
        return np.concatenate(out) if out else np.zeros(0)

    def predict(self, depth_mm: np.ndarray, boxes: Sequence[Sequence[float]]) -> np.ndarray:
        """One ray-relative orientation (radians) per (x0, y0, x1, y1) box in ``depth_mm``."""
        if not isinstance(depth_mm, np.ndarray) or depth_mm.ndim != 2 or depth_mm.dtype != np.uint16:
            raise ValueError("depth_mm must be a 2-D uint16 array (millimetres)")
        if len(boxes) == 0:
            return np.zeros(0)
        crops = np.stack([crop_depth(depth_mm, box, mode=self.crop_mode) for box in boxes])
        return self.predict_crops(crops)
