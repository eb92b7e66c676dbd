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
import time
from collections.abc import Iterable
from typing import Any

import msgpack
import numpy as np

from common.messages.limits import LIMITS


class MessageError(ValueError):
    """A payload that cannot be decoded or does not follow its schema; the message says where."""


class LimitError(MessageError):
    """A payload over one of the bounds of ``limits.py``; the message names the field, what it
    got and the limit (e.g. ``growl.detections.detections: 10000 entries > limit 32``)."""


# dtypes an array field may carry; anything else is rejected rather than guessed.
ALLOWED_DTYPES = {"|u1", "<u2", "<i4", "<i8", "<f4", "<f8", "|b1"}


def pack(schema: str, version: int, body: dict[str, Any]) -> bytes:
    """Serialise ``body`` under the envelope ``{"schema", "v", **body}``."""
    return msgpack.packb({"schema": schema, "v": version, **body}, use_bin_type=True)


def unpack(data: bytes | bytearray | memoryview, schema: str, version: int) -> dict[str, Any]:
    """Parse msgpack bytes and check the envelope; returns the map (schema and v included).

    The size limits of ``limits.py`` hold before and during parsing: the payload's byte count
    first, then every string, bin, array and map as msgpack builds it, and the entries of all
    containers together (a payload of tiny maps would otherwise become dicts ~60 times its size).
    """
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise MessageError(f"{schema}: payload must be bytes, got {type(data).__name__}")
    if len(data) == 0:
        raise MessageError(f"{schema}: empty payload")
    limit = LIMITS.payload_bytes(schema)
    if len(data) > limit:
        raise LimitError(f"{schema}: payload {len(data)} bytes > limit {limit}")
    obj = _unpack_bounded(data, schema, limit)
    if not isinstance(obj, dict):
        raise MessageError(f"{schema}: payload must be a msgpack map, got {type(obj).__name__}")
    got = obj.get("schema")
    if got != schema:
        raise MessageError(f"expected schema '{schema}', got {_short(got)}")
    v = obj.get("v")
    if type(v) is not int or v != version:  # exactly the int: True == 1 and 1.0 == 1 are not versions
        raise MessageError(f"{schema}: unsupported version {_short(v)} (this decoder reads v{version}, an integer)")
    return obj


class _EntryBudget:
    """msgpack hooks that count the entries of every array and map built so far and stop the
    parse once they exceed ``LIMITS.wire_total_entries`` (msgpack alone bounds each container)."""

    def __init__(self, schema: str) -> None:
        self.schema = schema
        self.left = LIMITS.wire_total_entries

    def _spend(self, n: int) -> None:
        self.left -= n + 1
        if self.left < 0:
            raise LimitError(f"{self.schema}: more than {LIMITS.wire_total_entries} list and map entries in all > limit")

    def on_list(self, items: list[Any]) -> list[Any]:
        self._spend(len(items))
        return items

    def on_map(self, entries: dict[Any, Any]) -> dict[Any, Any]:
        self._spend(len(entries))
        return entries


def _unpack_bounded(data: bytes | bytearray | memoryview, schema: str, max_bytes: int) -> Any:
    budget = _EntryBudget(schema)
    try:
        return msgpack.unpackb(
            data,
            raw=False,
            strict_map_key=True,
            max_str_len=LIMITS.wire_str_bytes,
            max_bin_len=max_bytes,
            max_array_len=LIMITS.wire_container_len,
            max_map_len=LIMITS.wire_container_len,
            max_ext_len=0,  # no extension types on this protocol
            list_hook=budget.on_list,
            object_hook=budget.on_map,
        )
    except LimitError:
        raise
    except Exception as exc:  # msgpack raises several types (ExtraData, FormatError, StackError, ValueError...)
        text = str(exc)
        if "exceeds max_" in text:  # msgpack's own words for its per-container limits
            raise LimitError(f"{schema}: a msgpack string, bin, list or map is over the limit ({text})") from None
        raise MessageError(f"{schema}: not a msgpack payload ({type(exc).__name__}: {text[:200]})") from None


def _short(value: Any) -> str:
    """``repr`` of a hostile value, cut short so a 60 KB string cannot flood the log."""
    text = repr(value)
    return text if len(text) <= 80 else f"{text[:77]}..."


def peek_schema(data: bytes) -> tuple[str | None, int | None]:
    """The (schema, v) of a payload without validating the rest; (None, None) if unreadable or
    over the size limits."""
    if len(data) > LIMITS.payload_bytes(""):
        return None, None
    try:
        obj = _unpack_bounded(data, "payload", LIMITS.payload_bytes(""))
    except MessageError:
        return None, None
    if not isinstance(obj, dict):
        return None, None
    return obj.get("schema"), obj.get("v")


# -- field checks -----------------------------------------------------------------------------


def field(obj: dict[str, Any], key: str, where: str) -> Any:
    if key not in obj:
        raise MessageError(f"{where}: missing field '{key}'")
    return obj[key]


def as_int(value: Any, where: str, minimum: int | None = None, maximum: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise MessageError(f"{where}: must be an integer, got {type(value).__name__}")
    if minimum is not None and value < minimum:
        raise MessageError(f"{where}: must be >= {minimum}, got {value}")
    if maximum is not None and value > maximum:
        raise LimitError(f"{where}: {value} > limit {maximum}")
    return value


def as_stamp(value: Any, where: str) -> int:
    """A capture stamp: ns since the epoch, >= 0 and no later than the receiver's clock plus
    ``LIMITS.stamp_future_s`` (a stamp far ahead would make every later frame look stale)."""
    stamp = as_int(value, where, 0)
    latest = time.time_ns() + int(LIMITS.stamp_future_s * 1e9)
    if stamp > latest:
        raise LimitError(
            f"{where}: {stamp} is {(stamp - latest) / 1e9 + LIMITS.stamp_future_s:.3g} s ahead of this clock"
            f" > limit {LIMITS.stamp_future_s:g} s"
        )
    return stamp


def as_float(value: Any, where: str, abs_max: float | None = None) -> float:
    """A finite number (int or float, never bool); with ``abs_max``, ``|value| <= abs_max``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MessageError(f"{where}: must be a number, got {type(value).__name__}")
    if not math.isfinite(value):
        raise MessageError(f"{where}: must be finite, got {value}")
    out = float(value)
    if abs_max is not None and not abs(out) <= abs_max:
        raise LimitError(f"{where}: {out!r} beyond the limit +-{abs_max:g}")
    return out


def as_opt_float(value: Any, where: str, abs_max: float | None = None) -> float | None:
    return None if value is None else as_float(value, where, abs_max)


def as_str(value: Any, where: str, max_chars: int = LIMITS.name_chars) -> str:
    """A string of at most ``max_chars`` characters (every string field is bounded)."""
    if not isinstance(value, str):
        raise MessageError(f"{where}: must be a string, got {type(value).__name__}")
    if len(value) > max_chars:
        raise LimitError(f"{where}: {len(value)} characters > limit {max_chars}")
    return value


def as_id(value: Any, where: str) -> str:
    """An identifier (robot, person, sha256, frame, service): a string of ``LIMITS.id_chars`` at most."""
    return as_str(value, where, LIMITS.id_chars)


def as_list(value: Any, where: str, max_len: int = LIMITS.wire_container_len) -> list[Any]:
    """A list of at most ``max_len`` entries, checked before any entry is looked at."""
    if not isinstance(value, (list, tuple)):
        raise MessageError(f"{where}: must be a list, got {type(value).__name__}")
    check_count(len(value), max_len, where)
    return list(value)


def as_map(value: Any, where: str, max_entries: int = LIMITS.wire_container_len) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise MessageError(f"{where}: must be a map, got {type(value).__name__}")
    check_count(len(value), max_entries, where)
    return value


def check_count(n: int, limit: int, where: str) -> None:
    """Reject a list or map of ``n`` entries above ``limit``, naming the field and the limit."""
    if n > limit:
        raise LimitError(f"{where}: {n} entries > limit {limit}")


def check_range(value: float, lo: float, hi: float, where: str) -> float:
    """``value`` within [lo, hi] (NaN never is)."""
    if not lo <= value <= hi:
        raise LimitError(f"{where}: {value!r} outside the limit [{lo:g}, {hi:g}]")
    return value


def as_box(value: Any, where: str) -> tuple[float, float, float, float]:
    """A pixel box ``[x0, y0, x1, y1]`` with x0 <= x1 and y0 <= y1, each within ``LIMITS.pixel_abs``."""
    items = as_list(value, where, 4)
    if len(items) != 4:
        raise MessageError(f"{where}: a box needs 4 numbers [x0, y0, x1, y1], got {len(items)}")
    x0, y0, x1, y1 = (as_float(v, f"{where}[{i}]", LIMITS.pixel_abs) for i, v in enumerate(items))
    if x1 < x0 or y1 < y0:
        raise MessageError(f"{where}: box corners out of order {[x0, y0, x1, y1]}")
    return (x0, y0, x1, y1)


def as_str_map(value: Any, where: str, max_entries: int = LIMITS.info_entries) -> dict[str, str]:
    m = as_map(value, where, max_entries)
    return {as_str(k, f"{where} key"): as_str(v, f"{where}.{k}") for k, v in m.items()}


def check_image_size(width: int, height: int, where: str) -> None:
    """An image of ``width`` x ``height`` pixels within ``LIMITS.image_side_px`` per side and
    ``LIMITS.image_pixels`` in all (checked before anything of that size is allocated)."""
    side = LIMITS.image_side_px
    if width > side or height > side:
        raise LimitError(f"{where}: {width}x{height} pixels, a side > limit {side}")
    if width * height > LIMITS.image_pixels:
        raise LimitError(f"{where}: {width}x{height} = {width * height} pixels > limit {LIMITS.image_pixels}")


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
    shape = [as_int(s, f"{where}.shape[{i}]", 0) for i, s in enumerate(as_list(field(m, "shape", where), f"{where}.shape", 8))]
    if ndim is not None and len(shape) != ndim:
        raise MessageError(f"{where}.shape: expected {ndim} dimensions, got {shape}")
    data = field(m, "data", where)
    if not isinstance(data, (bytes, bytearray)):
        raise MessageError(f"{where}.data: must be bytes, got {type(data).__name__}")
    expected = math.prod(shape) * np.dtype(dtype).itemsize  # Python ints: no overflow on hostile shapes
    if len(data) != expected:
        raise MessageError(f"{where}.data: {len(data)} bytes but dtype {dtype} and shape {shape} need {expected}")
    return np.frombuffer(data, dtype=np.dtype(dtype)).reshape(shape)
