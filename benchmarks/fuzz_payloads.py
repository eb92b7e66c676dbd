"""Malformed payloads made from valid ones, for the fuzz regression test and ``bench_fuzz``.

A hostile or broken client writes msgpack by hand (docs/PROTOCOL.md), so the mutations are those
of such a client: wrong types, huge, negative, NaN and tiny numbers, fields deleted, the version
as ``True`` or ``1.0``, truncated or flipped bytes, deep nesting, lists grown to thousands of
entries, long strings, image fields whose PNG or JPEG inflates far beyond the payload, plus the
exact cases issue 15 found (``fx`` of 5e-324 and 1e-9, 10,000 boxes, 10,000 people, an 8000x8000
PNG depth image). ``Mutator(valid, key)`` yields ``(category, payload)`` pairs deterministically
from its seed; each category says what a payload tests, so a report can count them.
"""

from __future__ import annotations

import copy
import random
import struct
import zlib
from collections.abc import Iterator
from functools import lru_cache
from typing import Any

import msgpack

KEYS = ("camera", "detections", "people")

# values a field is replaced with: every msgpack type, and numbers at every edge
WEIRD: tuple[Any, ...] = (
    None,
    True,
    False,
    0,
    -1,
    2**31,
    2**63 - 1,
    -(2**63),
    2**64 - 1,
    1.0,
    -0.0,
    5e-324,
    1e-9,
    1e9,
    1e300,
    -1e300,
    float("nan"),
    float("inf"),
    float("-inf"),
    "",
    "x",
    "é" * 300,
    "a" * 70_000,
    b"",
    b"\x00" * 7,
    b"\xff" * 5000,
    [],
    [1, "a", None],
    [0.0] * 4,
    [[1, 2]],
    {},
    {"a": 1},
    {"dtype": "<u2", "shape": [-1, 3], "data": b""},
    {"dtype": "<u2", "shape": [2**40, 2**40], "data": b""},
    {"format": "png", "dtype": "<u2", "shape": [4, 4], "data": b"\x89PNG"},
)

VERSIONS: tuple[Any, ...] = (True, 1.0, 2, 0, -1, "1", None, 2**40, [1])


@lru_cache(maxsize=2)
def png_bomb(side: int = 8000) -> bytes:
    """A real, decodable 16-bit grey PNG of ``side`` x ``side`` zero pixels: ~140 KB for 8000,
    128 MB once decoded (the image of issue 15's decompression case)."""
    raw_row = b"\x00" * (1 + 2 * side)  # filter byte + the row
    comp = zlib.compressobj(9)
    parts = [comp.compress(raw_row) for _ in range(side)]
    parts.append(comp.flush())
    idat = b"".join(parts)

    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)

    ihdr = struct.pack(">IIBBBBB", side, side, 16, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat) + chunk(b"IEND", b"")


def jpeg_claiming(jpeg: bytes, width: int, height: int) -> bytes:
    """``jpeg`` with its frame header rewritten to say ``width`` x ``height`` (the data stays small)."""
    out = bytearray(jpeg)
    pos = 2
    while pos + 9 < len(out):
        marker = out[pos + 1]
        if 0xC0 <= marker <= 0xC2:
            out[pos + 5 : pos + 7] = height.to_bytes(2, "big")
            out[pos + 7 : pos + 9] = width.to_bytes(2, "big")
            return bytes(out)
        pos += 2 + int.from_bytes(out[pos + 2 : pos + 4], "big")
    return bytes(out)


def _paths(obj: Any, prefix: tuple[Any, ...] = ()) -> Iterator[tuple[Any, ...]]:
    yield prefix
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj[:3]):
            yield from _paths(v, (*prefix, i))


def _get(obj: Any, path: tuple[Any, ...]) -> Any:
    for p in path:
        obj = obj[p]
    return obj


def _set(obj: Any, path: tuple[Any, ...], value: Any) -> Any:
    if not path:
        return value
    _get(obj, path[:-1])[path[-1]] = value
    return obj


def _pack(obj: Any) -> bytes:
    return msgpack.packb(obj, use_bin_type=True)


def _nested(depth: int) -> bytes:
    """A map whose ``junk`` field is ``depth`` lists deep (msgpack's own stack stops at 1024)."""
    return b"\x82\xa6schema\xa5growl\xa4junk" + b"\x91" * depth + b"\x00"


class Mutator:
    """Malformed variants of one valid payload of ``key`` (camera, detections or people)."""

    def __init__(self, valid: bytes, key: str, seed: int = 0) -> None:
        if key not in KEYS:
            raise ValueError(f"key must be one of {KEYS}, got {key!r}")
        self.valid = valid
        self.key = key
        self.rng = random.Random(seed)
        self.obj = msgpack.unpackb(valid, raw=False)
        self.paths = [p for p in _paths(self.obj) if p]
        self.list_field = {"camera": ("truth", "people"), "detections": ("detections",), "people": ("people",)}[key]

    def set_stamp(self, stamp_ns: int) -> None:
        """Give the valid payload (and so every later mutation) a new capture stamp: stages skip
        frames not newer than their last, so a fuzz run that wants its mutations to reach the
        step moves the stamp on."""
        self.obj["stamp_ns"] = int(stamp_ns)
        self.valid = _pack(self.obj)

    def named(self) -> list[tuple[str, bytes]]:
        """The cases issue 15 lists for this key, each once."""
        out = [("version True", self._with(("v",), True)), ("version 1.0", self._with(("v",), 1.0))]
        if self.key == "camera":
            for fx in (5e-324, 1e-9):
                out.append((f"camera fx {fx:g}", self._with(("camera", "fx"), fx)))
            out.append(("png bomb 8000x8000", self._png_bomb()))
        if self.key in ("detections", "people"):
            out.append((f"{self.list_field[0]} x10000", self.grown(10_000)))
        if self.key == "detections":
            for fx in (5e-324, 1e-9):
                out.append((f"camera fx {fx:g}", self._with(("camera", "fx"), fx)))
            for n in (100, 1000):
                out.append((f"detections x{n}", self.grown(n)))
        return out

    def __iter__(self) -> Iterator[tuple[str, bytes]]:
        yield from self.named()
        while True:
            yield self.one()

    def one(self) -> tuple[str, bytes]:
        """One random malformed payload and its category."""
        r = self.rng.random()
        if r < 0.45:
            path = self.rng.choice(self.paths)
            return "wrong value", self._with(path, self.rng.choice(WEIRD))
        if r < 0.55:
            path = self.rng.choice(self.paths)
            obj = copy.deepcopy(self.obj)
            del _get(obj, path[:-1])[path[-1]]
            return "field deleted", _pack(obj)
        if r < 0.62:
            return "wrong version", self._with(("v",), self.rng.choice(VERSIONS))
        if r < 0.65:
            return "wrong schema", self._with(("schema",), self.rng.choice(["growl.people", "growl.groups", "", "x" * 300]))
        if r < 0.80:
            data = bytearray(self.valid)
            for _ in range(self.rng.randint(1, 6)):
                data[self.rng.randrange(len(data))] = self.rng.randrange(256)
            if self.rng.random() < 0.4:
                data = data[: self.rng.randrange(len(data))]
            return "bytes corrupted", bytes(data) or b"\x00"
        if r < 0.90:
            return "oversized list", self.grown(self.rng.choice([33, 64, 257, 1000, 5000, 10_000]))
        if r < 0.93:
            return "deep nesting", _nested(self.rng.choice([100, 1000, 5000, 100_000]))
        if r < 0.96:
            return "many tiny maps", _pack({**self.obj, "junk": [[{}] * 1000] * self.rng.choice([30, 200])})
        if self.key == "camera":
            return "image bomb", self._png_bomb() if self.rng.random() < 0.5 else self._jpeg_bomb()
        return "long string", self._with(("robot",), "r" * self.rng.choice([65, 1000, 60_000]))

    # -- builders -----------------------------------------------------------------------------
    def _with(self, path: tuple[Any, ...], value: Any) -> bytes:
        return _pack(_set(copy.deepcopy(self.obj), path, value))

    def grown(self, n: int) -> bytes:
        """The valid payload with its main list (boxes, people, truth people) grown to ``n`` entries."""
        obj = copy.deepcopy(self.obj)
        items = _get(obj, self.list_field) if self.key != "camera" or obj.get("truth") else None
        if not isinstance(items, list) or not items:
            return _pack({**obj, "junk": [0] * n})
        _get(obj, self.list_field[:-1])[self.list_field[-1]] = [items[i % len(items)] for i in range(n)]
        return _pack(obj)

    def _png_bomb(self) -> bytes:
        obj = copy.deepcopy(self.obj)
        obj["depth"] = {"format": "png", "dtype": "<u2", "shape": list(obj["depth"]["shape"]), "data": png_bomb()}
        if self.rng.random() < 0.5:  # also the shape and camera claiming the size
            obj["depth"]["shape"] = [8000, 8000]
            obj["camera"].update(width=8000, height=8000)
        return _pack(obj)

    def _jpeg_bomb(self) -> bytes:
        obj = copy.deepcopy(self.obj)
        rgb = obj.get("rgb")
        if not isinstance(rgb, dict) or rgb.get("format") != "jpeg":
            return self._png_bomb()
        rgb["data"] = jpeg_claiming(rgb["data"], 8000, 8000)
        return _pack(obj)
