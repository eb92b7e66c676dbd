"""docs/PROTOCOL.md's worked example decodes, with plain msgpack and with our decoder, as documented.

``example_message`` is where the example comes from: the base64 block in the doc is
``groups.encode(example_message())`` (regenerate it with ``python -m tests.test_messages_protocol``),
and the tests check that the block still decodes to it, so the example cannot drift from the code.
"""

import base64
import re
import struct
import textwrap
from pathlib import Path

import msgpack
import numpy as np

from common.detection import Detection
from common.messages import groups
from common.messages.groups import GroupEntry, GroupModel, Groups
from common.messages.people import PersonEntry
from common.messages.trace import Stage

DOC = Path(__file__).resolve().parents[1] / "docs" / "PROTOCOL.md"
STAMP = 1_797_160_000_000_000_000
SHA = "34f75277" * 8


def example_message() -> Groups:
    """The documented payload: three people, one confirmed group track of two, a dense pair matrix."""
    people = (
        PersonEntry("p0", 2.1, 0.4, -2.6, Detection((156.5, 96.5, 284.5, 470.7), 0.99), 2.1),
        PersonEntry("p1", 2.0, -0.5, 2.4, Detection((352.5, 108.5, 408.5, 366.7), 1.0), 3.4),
        PersonEntry("p2", 4.5, 1.5, 0.3),
    )
    matrix = np.array([[0.0, 0.93, 0.02], [0.93, 0.0, 0.05], [0.02, 0.05, 0.0]], np.float32)
    return Groups(
        robot="robot",
        seq=1234,
        stamp_ns=STAMP,
        people=people,
        groups=(GroupEntry("g12", ("p0", "p1"), 0.93, (2.05, -0.05), STAMP - 3_200_000_000, 3.2),),
        model=GroupModel("growl", "growl-v1", SHA),
        latency_ms=41.5,
        frame_id="robot",
        pair_ids=("p0", "p1", "p2"),
        pair_probabilities=matrix,
        trace=(Stage("grouper", "growl-v1", SHA, "812@robot:1797159990000000000", STAMP + 38_000_000, STAMP + 41_500_000),),
    )


def example_payload() -> bytes:
    text = DOC.read_text()
    section = text.split("## Worked example", 1)[1]
    block = re.search(r"```\n([A-Za-z0-9+/=\n]+)```", section)
    assert block, "no base64 block under '## Worked example'"
    return base64.b64decode(block.group(1).replace("\n", ""))


def test_plain_msgpack_reads_the_documented_fields():
    msg = msgpack.unpackb(example_payload(), raw=False)
    assert msg["schema"] == "growl.groups" and msg["v"] == 2
    assert msg["seq"] == 1234 and msg["latency_ms"] == 41.5
    assert [g["members"] for g in msg["groups"]] == [["p0", "p1"]]
    assert msg["groups"][0]["id"] == "g12" and msg["groups"][0]["age_s"] == 3.2 and msg["tentative"] == []
    m = msg["pair_probabilities"]["dense"]
    n = m["shape"][0]
    probs = struct.unpack(f"<{n * n}f", m["data"])
    assert round(probs[1], 2) == 0.93
    assert msg["model"]["method"] == "growl"


def test_our_decoder_accepts_the_documented_example_and_it_is_the_code_s():
    g = groups.decode(example_payload())
    want = example_message()
    assert g.member_groups() == (("p0", "p1"),) and g.pair_ids == ("p0", "p1", "p2")
    assert g.trace[0].incarnation == "812@robot:1797159990000000000"
    assert g.groups == want.groups and g.people == want.people and g.trace == want.trace and g.model == want.model
    assert np.array_equal(g.pair_probabilities, want.pair_probabilities)
    assert (g.robot, g.seq, g.stamp_ns, g.latency_ms, g.frame_id) == (want.robot, want.seq, want.stamp_ns, 41.5, "robot")


def test_the_document_states_the_payload_size():
    assert f"A groups payload ({len(example_payload())} bytes)" in DOC.read_text()


if __name__ == "__main__":  # print the base64 block and size for docs/PROTOCOL.md
    data = groups.encode(example_message())
    print(f"A groups payload ({len(data)} bytes), base64:\n")
    print("\n".join(textwrap.wrap(base64.b64encode(data).decode(), 100)))
    print(msgpack.unpackb(data, raw=False))
