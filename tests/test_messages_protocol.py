"""docs/PROTOCOL.md's worked example decodes, with plain msgpack and with our decoder, as documented."""

import base64
import re
import struct
from pathlib import Path

import msgpack

from common.messages import groups

DOC = Path(__file__).resolve().parents[1] / "docs" / "PROTOCOL.md"


def example_payload() -> bytes:
    text = DOC.read_text()
    section = text.split("## Worked example", 1)[1]
    block = re.search(r"```\n([A-Za-z0-9+/=\n]+)```", section)
    assert block, "no base64 block under '## Worked example'"
    return base64.b64decode(block.group(1).replace("\n", ""))


def test_plain_msgpack_reads_the_documented_fields():
    msg = msgpack.unpackb(example_payload(), raw=False)
    assert msg["schema"] == "growl.groups" and msg["v"] == 1
    assert msg["seq"] == 1234 and msg["latency_ms"] == 41.5
    assert [g["members"] for g in msg["groups"]] == [["p0", "p1"]]
    m = msg["pair_probabilities"]["matrix"]
    n = m["shape"][0]
    probs = struct.unpack(f"<{n * n}f", m["data"])
    assert round(probs[1], 2) == 0.93
    assert msg["model"]["method"] == "growl"


def test_our_decoder_accepts_the_documented_example():
    g = groups.decode(example_payload())
    assert g.member_groups() == (("p0", "p1"),) and g.pair_ids == ("p0", "p1", "p2")
    assert g.trace[0].incarnation == "812@robot:1797159990000000000"
