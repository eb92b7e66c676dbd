"""The envelope every payload shares, and the field checks its decoders use.

A payload is one msgpack map. Two keys identify it: ``schema`` (e.g. ``"growl.groups"``) and ``v``
(an integer major version). A decoder accepts only its own schema name and major version, so a
consumer never silently misreads a payload from a newer or different producer. Every problem is
raised as ``MessageError`` naming the schema and the field that is wrong.

Arrays travel as ``{"dtype": "<u2", "shape": [480, 640], "data": <raw bytes>}`` (little-endian
numpy dtype strings); images may instead be ``{"format": "png"|"jpeg", "shape": [...], "data": ...}``
(see ``common/messages/image.py``). Never pickle across a process boundary.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import msgpack
import numpy as np


class MessageError(ValueError):
    """A payload that cannot be decoded or does not follow its schema; the message says where."""


# dtypes an array field may carry; anything else is rejected rather than guessed.
ALLOWED_DTYPES = {"|u1", "<u2", "<i4", "<i8", "<f4", "<f8", "|b1"}


def pack(schema: str, version: int, body: dict[str, Any]) -> bytes:
    """Serialise ``body`` under the envelope ``{"schema", "v", **body}``."""
    return msgpack.packb({"schema": schema, "v": version, **body}, use_bin_type=True)


def unpack(data: bytes | bytearray | memoryview, schema: str, version: int) -> dict[str, Any]:
    """Parse msgpack bytes and check the envelope; returns the map (schema and v included)."""
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise MessageError(f"{schema}: payload must be bytes, got {type(data).__name__}")
    if len(data) == 0:
        raise MessageError(f"{schema}: empty payload")
    try:
        obj = msgpack.unpackb(data, raw=False, strict_map_key=True)
    except Exception as exc:  # msgpack raises several types (ExtraData, FormatError, ValueError...)
        raise MessageError(f"{schema}: not a msgpack payload ({type(exc).__name__}: {exc})") from None
    if not isinstance(obj, dict):
        raise MessageError(f"{schema}: payload must be a msgpack map, got {type(obj).__name__}")
    got = obj.get("schema")
    if got != schema:
        raise MessageError(f"expected schema '{schema}', got {got!r}")
    v = obj.get("v")
    if v != version:
        raise MessageError(f"{schema}: unsupported version {v!r} (this decoder reads v{version})")
    return obj


def peek_schema(data: bytes) -> tuple[str | None, int | None]:
    """The (schema, v) of a payload without validating the rest; (None, None) if unreadable."""
    try:
        obj = msgpack.unpackb(data, raw=False)
    except Exception:
        return None, None
    if not isinstance(obj, dict):
        return None, None
    return obj.get("schema"), obj.get("v")


# -- field checks -----------------------------------------------------------------------------


def field(obj: dict[str, Any], key: str, where: str) -> Any:
    if key not in obj:
        raise MessageError(f"{where}: missing field '{key}'")
    return obj[key]


def as_int(value: Any, where: str, minimum: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise MessageError(f"{where}: must be an integer, got {type(value).__name__}")
    if minimum is not None and value < minimum:
        raise MessageError(f"{where}: must be >= {minimum}, got {value}")
    return value


def as_float(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MessageError(f"{where}: must be a number, got {type(value).__name__}")
    if not math.isfinite(value):
        raise MessageError(f"{where}: must be finite, got {value}")
    return float(value)


def as_opt_float(value: Any, where: str) -> float | None:
    return None if value is None else as_float(value, where)


def as_str(value: Any, where: str) -> str:
    if not isinstance(value, str):
        raise MessageError(f"{where}: must be a string, got {type(value).__name__}")
    return value


def as_list(value: Any, where: str) -> list[Any]:
    if not isinstance(value, (list, tuple)):
        raise MessageError(f"{where}: must be a list, got {type(value).__name__}")
    return list(value)


def as_map(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise MessageError(f"{where}: must be a map, got {type(value).__name__}")
    return value


def as_box(value: Any, where: str) -> tuple[float, float, float, float]:
    """A pixel box ``[x0, y0, x1, y1]`` with x0 <= x1 and y0 <= y1."""
    items = as_list(value, where)
    if len(items) != 4:
        raise MessageError(f"{where}: a box needs 4 numbers [x0, y0, x1, y1], got {len(items)}")
    x0, y0, x1, y1 = (as_float(v, f"{where}[{i}]") for i, v in enumerate(items))
    if x1 < x0 or y1 < y0:
        raise MessageError(f"{where}: box corners out of order {[x0, y0, x1, y1]}")
    return (x0, y0, x1, y1)


def as_str_map(value: Any, where: str) -> dict[str, str]:
    m = as_map(value, where)
    return {as_str(k, f"{where} key"): as_str(v, f"{where}.{k}") for k, v in m.items()}


# -- arrays -----------------------------------------------------------------------------------


def encode_array(array: np.ndarray) -> dict[str, Any]:
    """``{"dtype", "shape", "data"}`` with a little-endian dtype string."""
    a = np.ascontiguousarray(array)
    if a.dtype.byteorder == ">":
        a = a.astype(a.dtype.newbyteorder("<"))
    dtype = a.dtype.str
    if dtype not in ALLOWED_DTYPES:
        raise MessageError(f"array dtype {dtype} is not one of {sorted(ALLOWED_DTYPES)}")
    return {"dtype": dtype, "shape": list(a.shape), "data": a.tobytes()}


def decode_array(value: Any, where: str, dtypes: Iterable[str] | None = None, ndim: int | None = None) -> np.ndarray:
    """Inverse of ``encode_array``; checks dtype, shape and byte count. The result is read-only."""
    m = as_map(value, where)
    dtype = as_str(field(m, "dtype", where), f"{where}.dtype")
    allowed = set(dtypes) if dtypes is not None else ALLOWED_DTYPES
    if dtype not in allowed:
        raise MessageError(f"{where}.dtype: {dtype!r} not allowed here (allowed: {sorted(allowed)})")
    shape = [as_int(s, f"{where}.shape[{i}]", 0) for i, s in enumerate(as_list(field(m, "shape", where), f"{where}.shape"))]
    if ndim is not None and len(shape) != ndim:
        raise MessageError(f"{where}.shape: expected {ndim} dimensions, got {shape}")
    data = field(m, "data", where)
    if not isinstance(data, (bytes, bytearray)):
        raise MessageError(f"{where}.data: must be bytes, got {type(data).__name__}")
    expected = math.prod(shape) * np.dtype(dtype).itemsize  # Python ints: no overflow on hostile shapes
    if len(data) != expected:
        raise MessageError(f"{where}.data: {len(data)} bytes but dtype {dtype} and shape {shape} need {expected}")
    return np.frombuffer(data, dtype=np.dtype(dtype)).reshape(shape)
