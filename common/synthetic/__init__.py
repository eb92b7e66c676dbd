"""Synthetic RGB-D scenes of people in conversational groups, with labels.

``synthetic_scene(seed)`` is the one-call entry point (deterministic per seed). The parts:
``layout`` (who stands where, F-formations, appearance; furniture and walls), ``body``
(articulated ellipsoid people), ``raycast`` (analytic ray casting), ``sensor`` (Kinect-like depth
noise and holes), ``render`` (frames and labels), ``crops`` (orientation-training depth crops).
"""

from __future__ import annotations

import inspect
from typing import Any

import numpy as np

from common.camera import DEFAULT_CAMERA, CameraModel
from common.synthetic.layout import Props, SceneActor, sample_layout, sample_props
from common.synthetic.render import SyntheticFrame, render

_RENDER_OPTIONS = ("scale", "min_visible_px", "noise")
_PROP_OPTIONS = ("furniture", "walls")


def synthetic_scene(seed: int, camera: CameraModel = DEFAULT_CAMERA, **options: Any) -> SyntheticFrame:
    """Sample a layout (``sample_layout`` keyword options), props (``furniture=(lo, hi)``,
    ``walls=bool``) and render it (``scale``, ``min_visible_px``, ``noise``); the same seed and
    options always give the same frame."""
    render_opts = {k: options.pop(k) for k in _RENDER_OPTIONS if k in options}
    prop_opts = {k: options.pop(k) for k in _PROP_OPTIONS if k in options}
    known = set(inspect.signature(sample_layout).parameters) - {"rng", "camera"}
    unknown = sorted(set(options) - known)
    if unknown:
        raise ValueError(
            f"synthetic_scene: unknown option(s) {', '.join(unknown)} "
            f"(layout: {', '.join(sorted(known))}; props: {', '.join(_PROP_OPTIONS)}; render: {', '.join(_RENDER_OPTIONS)})"
        )
    rng = np.random.default_rng(seed)
    actors = sample_layout(rng, camera=camera, **options)
    props = sample_props(rng, actors, camera=camera, **prop_opts)
    return render(actors, camera, rng, props=props, **render_opts)


__all__ = ["Props", "SceneActor", "SyntheticFrame", "render", "sample_layout", "sample_props", "synthetic_scene"]
