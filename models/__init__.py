"""The bundled models, shipped as package data so an installed copy finds them beside its code.

``growl/`` holds the GROWL grouper's ``default.pt`` and its manifest ``default.json``;
``orientation/`` holds the biternion network (``biternion.pt``, its ONNX export and
``manifest.json``). Code asks :func:`common.paths.bundled_model_dir` for these folders, never a path
computed from a source file's location.
"""
