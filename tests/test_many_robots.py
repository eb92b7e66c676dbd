"""One grouper for many robots: the per-robot inbox, robot selection, simulated robots in the replay
tool, and, on the loopback, one grouper process serving every robot (``--robot '*'``) and a list.

The multi-process tests run a router, a grouper with the proximity method (it loads in well under a
second, so the 2-core machine is not kept busy) and the replay tool for three simulated robots, each
a separate process on a free loopback port with a random namespace; readiness is the grouper's
liveliness token, never a sleep.
"""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import zenoh

from common.health import service_infos, wait_alive
from common.keys import ALL_GROUPS, EveryRobotKeys, Keys, RobotSelection, robot_of_key
from common.messages import groups, people
from common.runtime.keyed_inbox import KeyedInbox
from common.runtime.local_pipeline import LocalPipeline
from common.scene import Frame, Person
from common.scene_io import write_frames
from services.grouper.history import GroupsHistory
from services.grouper.robot_outputs import RobotOutputs
from services.sources.replay import interleaved_sends, people_from_frame, simulated_robot_ids

# -- the per-robot inbox ---------------------------------------------------------------------------


def test_a_busy_robot_drops_only_its_own_frames():
    drops: list[int] = []
    inbox = KeyedInbox(on_drop=lambda: drops.append(1))
    inbox.add("ns/*/people", capacity=3)
    for i in range(10):  # robot a floods, robot b sends one frame
        inbox.push_keyed("ns/*/people", "ns/a/people", b"a%d" % i)
    inbox.push_keyed("ns/*/people", "ns/b/people", b"b0")
    first = inbox.wait(0.1)
    assert [i.data for i in first] == [b"a7", b"a8", b"a9"] and inbox.last_key == "ns/a/people"
    second = inbox.wait(0.1)
    assert [i.data for i in second] == [b"b0"] and second[0].key == "ns/b/people" and inbox.last_key == "ns/b/people"
    assert len(drops) == 7 and inbox.wait(0.01) == []


def test_robots_are_served_first_come_first_served():
    inbox = KeyedInbox()
    inbox.add("ns/*/people", capacity=3)
    for robot in ("c", "a", "b"):
        inbox.push_keyed("ns/*/people", f"ns/{robot}/people", robot.encode())
    inbox.push_keyed("ns/*/people", "ns/c/people", b"c2")  # c is already waiting: keeps its turn
    order = [inbox.wait(0.1) for _ in range(3)]
    assert [[i.data for i in batch] for batch in order] == [[b"c", b"c2"], [b"a"], [b"b"]]


def test_more_robots_than_the_limit_are_refused_and_reported():
    refused: list[tuple[str, str]] = []
    inbox = KeyedInbox(on_refused=lambda item, why: refused.append((item.key, why)), max_keys=2)
    inbox.add("ns/*/people", capacity=1)
    for robot in ("r0", "r1", "r2", "r0"):
        inbox.push_keyed("ns/*/people", f"ns/{robot}/people", b"x")
    assert inbox.keys() == ["ns/r0/people", "ns/r1/people"]
    assert refused and refused[0][0] == "ns/r2/people" and "more than 2 keys" in refused[0][1]
    assert len(refused) == 1


def test_wait_blocks_until_a_frame_comes():
    inbox = KeyedInbox()
    inbox.add("ns/x/people", capacity=1)
    threading.Timer(0.05, lambda: inbox.push("ns/x/people", b"late")).start()
    start = time.monotonic()
    items = inbox.wait(2.0)
    assert [i.data for i in items] == [b"late"] and time.monotonic() - start < 1.5


# -- robot selection and keys ------------------------------------------------------------------------


def test_robot_selection_parses_every_robot_and_lists():
    assert RobotSelection.parse("*").every and RobotSelection.parse("*").spec == "*"
    sel = RobotSelection.parse("a, b,c")
    assert sel.robots == ("a", "b", "c") and sel.includes("b") and not sel.includes("d") and not sel.every
    assert RobotSelection.parse("robot").robots == ("robot",)


@pytest.mark.parametrize(
    ("spec", "reason"), [("a,a", "repeat"), ("a,,b", "non-empty"), ("a,b*", "may only contain"), ("", "comma list")]
)
def test_unusable_robot_selections_are_refused_with_a_reason(spec, reason):
    with pytest.raises(ValueError, match=reason):
        RobotSelection.parse(spec)


def test_every_robot_keys_are_wildcards_over_each_robots_keys():
    every, one = EveryRobotKeys("ns"), Keys("ns", "r7")
    for pattern, key in ((every.people, one.people), (every.groups, one.groups), (every.alive("grouper"), one.alive("grouper"))):
        assert zenoh.KeyExpr(pattern).includes(zenoh.KeyExpr(key))
    assert robot_of_key(one.people) == "r7" and robot_of_key(one.groups) == "r7"
    with pytest.raises(ValueError, match="every robot"):
        EveryRobotKeys("ns", "r1")


# -- simulated robots in the replay tool ---------------------------------------------------------------


def test_simulated_robots_interleave_and_start_at_spread_frames():
    robots = simulated_robot_ids("robot", 3)
    assert robots == ("robot0", "robot1", "robot2")
    sends = list(interleaved_sends(robots, 6))
    assert len(sends) == 18 and [s.robot for s in sends[:6]] == ["robot0", "robot1", "robot2"] * 2
    assert [s.index for s in sends if s.robot == "robot1"] == [2, 3, 4, 5, 0, 1]
    assert [s.index for s in sends if s.robot == "robot0"] == list(range(6))
    with pytest.raises(ValueError, match="--robots"):
        simulated_robot_ids("robot", 0)


# -- per-robot outputs and their queries (no Zenoh session: a fake query) -------------------------------


class FakeQuery:
    def __init__(self, key_expr: str, parameters: list[tuple[str, str]] | None = None) -> None:
        self.key_expr = key_expr
        self.parameters = parameters or []
        self.replies: list[tuple[str, bytes]] = []
        self.errors: list[str] = []

    def reply(self, key: str, data: bytes, encoding: str = "") -> None:
        self.replies.append((key, data))

    def reply_err(self, text: str) -> None:
        self.errors.append(text)


def _outputs(selection: str) -> RobotOutputs:
    return RobotOutputs("ns", RobotSelection.parse(selection), lambda k: None, lambda k: GroupsHistory(5), 5, max_robots=3)


def test_each_robot_keeps_its_own_history_and_wildcard_queries_answer_every_robot():
    outputs = _outputs("*")
    for i in range(4):
        outputs.get("a").history.add(b"a%d" % i)
    outputs.get("b").history.add(b"b0")
    q = FakeQuery("groups/**")
    outputs.answer(q)
    assert sorted(q.replies) == [("groups/a", b"a3"), ("groups/b", b"b0")] and not q.errors
    q = FakeQuery("groups/a", [("last", "3")])
    outputs.answer(q)
    assert q.replies == [("groups/a", b"a1"), ("groups/a", b"a2"), ("groups/a", b"a3")]
    q = FakeQuery("groups/zz")
    outputs.answer(q)
    assert q.errors == ["no groups yet: nothing received on ns/zz/people"] and not q.replies
    q = FakeQuery("groups/a", [("last", "9")])
    outputs.answer(q)
    assert q.errors and "between 1 and 5" in q.errors[0]


def test_listed_robots_exist_from_the_start_and_others_are_refused():
    outputs = _outputs("a,b")
    assert outputs.robots() == ["a", "b"]
    q = FakeQuery("groups/b")
    outputs.answer(q, "b")
    assert q.errors == ["no groups yet: nothing received on ns/b/people"]
    with pytest.raises(ValueError, match="not served"):
        outputs.get("c")
    every = _outputs("*")
    for robot in ("r0", "r1", "r2"):
        every.get(robot)
    with pytest.raises(ValueError, match="already serves 3 robots"):
        every.get("r3")


# -- on the loopback: one grouper process, three robots ----------------------------------------------------


def _frame(i: int) -> Frame:
    """Two people facing each other 1 m apart and one far away, shifted per frame."""
    dx = 0.01 * i
    return Frame(f"f{i}", (Person("a", dx, 0.0, 0.0), Person("b", 1.0 + dx, 0.0, 3.14), Person("c", 8.0, 8.0, 1.0)))


class Collector:
    """Every groups sample of the namespace's robots, by robot."""

    def __init__(self) -> None:
        self.by_robot: dict[str, list[groups.Groups]] = {}
        self.lock = threading.Lock()

    def __call__(self, sample: zenoh.Sample) -> None:
        msg = groups.decode(sample.payload.to_bytes())
        with self.lock:
            self.by_robot.setdefault(robot_of_key(str(sample.key_expr)), []).append(msg)

    def seqs(self, robot: str) -> list[int]:
        with self.lock:
            return [g.seq for g in self.by_robot.get(robot, [])]


def _wait(predicate, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


@pytest.fixture
def system(tmp_path: Path):
    p = LocalPipeline(tmp_path, prefix="mr")
    try:
        p.start_router()
        yield p
    finally:
        p.stop_all()


def _start_grouper(p: LocalPipeline, robot_spec: str, robots_to_wait: list[str], *more: str) -> None:
    p.start("grouper", "-m", "services.grouper", "--method", "proximity", "--robot", robot_spec, *more)
    for robot in robots_to_wait:
        assert p.session is not None
        keys = Keys(p.keys.namespace, robot)
        deadline = time.monotonic() + 60
        while "grouper" not in wait_alive(p.session, keys, {"grouper"}, timeout_s=1.0):
            assert p.procs["grouper"].poll() is None, p.log_text("grouper")
            assert time.monotonic() < deadline, f"grouper not alive for {robot}: {p.log_text('grouper')}"


def test_one_grouper_serves_every_robot_of_the_replay_tool(system: LocalPipeline, tmp_path: Path):
    p = system
    assert p.session is not None
    history_dir = tmp_path / "history"
    history_dir.mkdir()
    _start_grouper(p, "*", ["robot0", "robot2"], "--history-dir", str(history_dir))  # one wildcard token: alive for any robot
    collector = Collector()
    sub = p.session.declare_subscriber(EveryRobotKeys(p.keys.namespace).groups, collector)
    data = tmp_path / "sim" / "frames.jsonl"  # replayed as frame_id "sim"
    data.parent.mkdir()
    write_frames(data, [_frame(i) for i in range(8)])
    replay = subprocess.run(
        [sys.executable, "-m", "services.sources", "replay", "--dataset", str(data), "--robots", "3", "--rate", "20"]
        + ["--limit", "8", "--robot", "robot", "--wait-subscriber", "5"],
        env=p.env,
        cwd=p.log_dir,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert replay.returncode == 0, replay.stderr
    robots = ["robot0", "robot1", "robot2"]
    _wait(lambda: all(len(collector.seqs(r)) >= 6 for r in robots), 20, "groups of the three robots")
    # each robot's own frames, in its own order: robot1 starts a third into the file
    assert collector.seqs("robot0")[:3] == [0, 1, 2] and collector.seqs("robot1")[0] in (2, 3)
    for robot in robots:
        last = collector.by_robot[robot][-1]
        assert last.robot == robot and last.frame_id == "sim" and {q.id for q in last.people} == {"a", "b", "c"}

    replies = [r.ok for r in p.session.get(ALL_GROUPS, timeout=3.0) if r.ok is not None]
    assert sorted(str(s.key_expr) for s in replies) == [f"groups/{r}" for r in robots]
    history = [
        groups.decode(r.ok.payload.to_bytes())
        for r in p.session.get("groups/robot1?last=4", timeout=3.0, consolidation=zenoh.ConsolidationMode.NONE)
        if r.ok is not None
    ]
    assert [g.robot for g in history] == ["robot1"] * 4 and [g.seq for g in history] == collector.seqs("robot1")[-4:]

    # a payload that says it is robot2's but comes on robot0's key is rejected, nothing published for it
    pub = p.session.declare_publisher(Keys(p.keys.namespace, "robot0").people)
    pub.put(people.encode(people_from_frame(_frame(0), "robot2", 999, "test")))
    infos: dict = {}

    def rejected() -> bool:
        infos.update(service_infos(p.session, Keys(p.keys.namespace, "robot1")))
        info = infos.get("grouper")
        return info is not None and not isinstance(info, dict) and info.counters["rejected"] >= 1

    _wait(rejected, 10, "the grouper to reject a payload of another robot")
    info = infos["grouper"]
    assert "robot0/people" in (info.last_rejection or "") and "robot2" in (info.last_rejection or "")
    assert info.config["robots"] == "*" and set(str(info.config["robots_seen"]).split(",")) == set(robots)
    assert 999 not in collector.seqs("robot2") + collector.seqs("robot0")
    sub.undeclare()
    assert p.stop("grouper") == 0

    # restarted, it answers every robot's history at once, before any robot sends again
    _start_grouper(p, "*", ["robot1"], "--history-dir", str(history_dir))
    replies = [
        groups.decode(r.ok.payload.to_bytes())
        for r in p.session.get("groups/*?last=3", timeout=3.0, consolidation=zenoh.ConsolidationMode.NONE)
        if r.ok is not None
    ]
    assert sorted((g.robot, g.seq) for g in replies) == sorted((r, s) for r in robots for s in collector.seqs(r)[-3:])
    assert p.stop("grouper") == 0


def test_a_grouper_for_a_list_serves_those_robots_only(system: LocalPipeline):
    p = system
    assert p.session is not None
    _start_grouper(p, "ra,rb", ["ra", "rb"])
    infos = service_infos(p.session, Keys(p.keys.namespace, "rb"))
    info = infos["grouper"]
    assert not isinstance(info, dict) and info.robot == "rb" and info.config["robots"] == "ra,rb"
    assert "grouper" not in wait_alive(p.session, Keys(p.keys.namespace, "rc"), {"grouper"}, timeout_s=0.5)
    collector = Collector()
    sub = p.session.declare_subscriber(EveryRobotKeys(p.keys.namespace).groups, collector)
    pubs = {r: p.session.declare_publisher(Keys(p.keys.namespace, r).people) for r in ("ra", "rb", "rc")}
    for seq in range(5):
        for robot, pub in pubs.items():
            pub.put(people.encode(people_from_frame(_frame(seq), robot, seq, "test")))
        time.sleep(0.05)
    _wait(lambda: len(collector.seqs("ra")) >= 4 and len(collector.seqs("rb")) >= 4, 10, "groups of ra and rb")
    assert collector.seqs("rc") == []
    errors = [r.err.payload.to_string() for r in p.session.get("groups/ra?last=0", timeout=3.0) if r.err is not None]
    assert errors and "last must be between 1" in errors[0]
    sub.undeclare()
    assert p.stop("grouper") == 0
