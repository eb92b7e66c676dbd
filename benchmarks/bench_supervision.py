"""Clean stops and supervision of the deployed pipeline: stop time of every process, and how long a
killed service takes to come back and groups to flow again.

    python -m benchmarks.bench_supervision [--rounds 3] [--cold-rounds 2] [--json out.json]
    python -m benchmarks.make_results --section supervision     # the same with the defaults, into RESULTS.md

Each round runs ``deploy/start.sh --demo`` in a fresh run folder on a free loopback port and a
private namespace (router, detector, orientation, grouper and the demo camera under the supervisor),
plus a dataset replay source (``python -m services.sources replay``, another robot id) started here.
``--rounds`` run with the default warm standby spares (``GROWL_SPARES=1``: before each kill the
benchmark waits until that service's spare has loaded, the steady state of a running robot), then
``--cold-rounds`` with ``GROWL_SPARES=0`` (a fresh process per restart), side by side.
Once groups arrive it kills the detector, the orientation service and the grouper in turn with
SIGKILL and measures, for each, the seconds from the kill to

* **alive**: its liveliness token is back (the supervisor restarted it after its back-off, 0.5 s
  for a first failure, and it loaded its model);
* **groups**: the first groups payload whose trace shows the new process (a new ``incarnation`` of
  that service), received here;

and checks that its info says ``restarts`` 1 with the cause, and (grouper) that ``?last=100``
right after its restart still returns results from before the kill (the history file). Then it
SIGTERMs the replay source (timed here, as its parent) and runs ``deploy/stop.sh``, whose report
gives each supervised process's exit status and the seconds from its SIGTERM to its exit, measured
by the supervisor, its parent. Targets (issue 15): every process exits within 2 s of SIGTERM with
status 0 and no SIGKILL; a killed service is back and groups flow again within 5 s.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from common.runtime.local_pipeline import Deployment, GroupsWatch, incarnation, parse_stop_report

ROOT = Path(__file__).resolve().parents[1]
SERVICES = ("detector", "orientation", "grouper")
STOP_TARGET_S = 2.0
RESTART_TARGET_S = 5.0


def loaded_spares(run_dir: Path, name: str) -> int:
    """How many standby spares of ``name`` have loaded so far (their log line)."""
    return len(re.findall(r"standby spare \(pid \d+\) loaded", (run_dir / f"{name}.log").read_text()))


def wait_spares(run_dir: Path, wanted: dict[str, int], timeout_s: float = 180) -> None:
    deadline = time.monotonic() + timeout_s
    while any(loaded_spares(run_dir, n) < k for n, k in wanted.items()):
        if time.monotonic() > deadline:
            raise RuntimeError(f"spares not loaded after {timeout_s} s: {wanted}; logs in {run_dir}")
        time.sleep(0.2)


def one_round(run_dir: Path, spares: bool = True) -> dict[str, Any]:
    from common.health import service_infos, wait_alive
    from common.keys import Keys
    from common.runtime.zenoh_config import ZenohSettings, open_session

    d = Deployment(run_dir)
    d.env["GROWL_SPARES"] = "1" if spares else "0"
    d.start()
    keys = Keys(d.namespace, d.robot)
    result: dict[str, Any] = {"restarts": {}, "stops": {}, "load_1min": [os.getloadavg()[0]]}
    replay = None
    session = open_session(ZenohSettings(mode="client", connect=(d.endpoint,)), timeout_s=20)
    try:
        watch = GroupsWatch(session, keys.groups)
        if watch.first_after(time.monotonic() - 600, lambda m: True, 60) is None:
            raise RuntimeError(f"no groups within 60 s of the start; logs in {run_dir}")
        replay_cmd = [sys.executable, "-m", "services.sources", "replay", "--dataset", "salsa_ps", "--loop"]
        with (run_dir / "replay.log").open("w") as log:
            replay = subprocess.Popen(
                [*replay_cmd, "--robot", f"{d.robot}x", "--wait-subscriber", "0"], env=d.env, stdout=log, stderr=subprocess.STDOUT
            )
        for service in SERVICES:
            if spares:
                wait_spares(run_dir, {service: 1})
            time.sleep(2.0)  # a steady flow before each kill
            with watch.lock:
                before = incarnation(watch.items[-1][1], service)
            t0 = time.monotonic()
            os.kill(d.pid(service), signal.SIGKILL)
            seen = wait_alive(session, keys, {service}, timeout_s=0.05)  # the old token may linger a moment
            deadline = time.monotonic() + 30
            alive_s = None
            while time.monotonic() < deadline:
                infos = service_infos(session, keys, timeout_s=0.5)
                info = infos.get(service)
                if info is not None and not isinstance(info, dict) and info.config.get("restarts", 0) >= 1:
                    alive_s = time.monotonic() - t0
                    break
            groups_s = watch.first_after(t0, lambda m, s=service, b=before: incarnation(m, s) not in (None, b), 30)
            info = service_infos(session, keys, timeout_s=1.0).get(service)
            config = {} if info is None or isinstance(info, dict) else dict(info.config)
            entry: dict[str, Any] = {
                "alive_s": alive_s,
                "groups_s": groups_s,
                "restarts": config.get("restarts"),
                "last_exit": config.get("last_exit"),
                "token_seen_right_after_kill": sorted(seen),
            }
            if service == "grouper":
                import zenoh

                from common.messages import groups

                replies = session.get(f"{keys.groups}?last=100", timeout=2.0, consolidation=zenoh.ConsolidationMode.NONE)
                stamps = [groups.decode(r.ok.payload.to_bytes()) for r in replies if r.ok is not None]
                entry["history_after_restart"] = len(stamps)
                entry["history_from_before_kill"] = sum(incarnation(m, "grouper") == before for m in stamps)
            result["restarts"][service] = entry
            result["load_1min"].append(os.getloadavg()[0])
        if spares:  # stop in the steady state too (every spare loaded, the grouper's second one included)
            wait_spares(run_dir, {"detector": 2, "orientation": 2, "grouper": 2})
        t0 = time.monotonic()
        replay.send_signal(signal.SIGTERM)
        code = replay.wait(30)
        result["stops"]["replay"] = {"how": f"exit code {code}", "seconds": time.monotonic() - t0}
        replay = None
    finally:
        if replay is not None:
            replay.kill()
        session.close()
        rc, text, took = d.stop()
    result["stop_sh"] = {"rc": rc, "seconds": took, "output": text, "sigkill": "SIGKILL" in text or "killing" in text}
    result["stops"].update(parse_stop_report(text))
    return result


def supervision_data(rounds: int = 3, cold_rounds: int = 2) -> dict[str, Any]:
    modes: dict[str, list[dict[str, Any]]] = {"spares": [], "cold": []}
    for mode, n in (("spares", rounds), ("cold", cold_rounds)):
        for i in range(n):
            with tempfile.TemporaryDirectory(prefix=f"growl-sv-{mode}{i}-") as tmp:
                modes[mode].append(one_round(Path(tmp), spares=mode == "spares"))
                print(f"{mode} round {i + 1}/{n}: {summary_line(modes[mode][-1])}", flush=True)
    return {"rounds": rounds, "cold_rounds": cold_rounds, "modes": modes}


def summary_line(run: dict[str, Any]) -> str:
    stops = ", ".join(f"{n} {v['seconds']:.2f} s ({v['how']})" for n, v in run["stops"].items())
    restarts = ", ".join(f"{n} alive {v['alive_s']} s groups {v['groups_s']} s" for n, v in run["restarts"].items())
    return f"stops: {stops}; restarts: {restarts}; stop.sh rc {run['stop_sh']['rc']}"


def _fmt(values: list[float | None]) -> str:
    got = [v for v in values if v is not None]
    if not got:
        return "never"
    missing = len(values) - len(got)
    text = f"{statistics.median(got):.2f} (max {max(got):.2f})"
    return text + (f", {missing} never" if missing else "")


def supervision_section(data: dict[str, Any]) -> str:
    modes = data["modes"]
    spares, cold = modes["spares"], modes["cold"]
    every = spares + cold
    order = ("demo", "replay", "grouper-spare", "grouper", "orientation-spare", "orientation", "detector-spare", "detector")
    names = [n for n in (*order, "router") if any(n in r["stops"] for r in every)]
    lines = [
        "## Clean stops and supervision",
        "",
        f"`python -m benchmarks.bench_supervision --rounds {data['rounds']} --cold-rounds {data['cold_rounds']}`: each round",
        "runs `deploy/start.sh --demo` (every process under the supervisor) plus a dataset replay source on a free",
        "loopback port, kills each service once with SIGKILL while the demo camera runs, then stops everything with",
        f"`deploy/stop.sh`. {len(spares)} rounds with warm standby spares (the default; each kill once that service's",
        f"spare has loaded), {len(cold)} with `GROWL_SPARES=0` (a fresh process per restart). Seconds, median over the",
        "rounds (max); targets: exit within 2 s of SIGTERM with status 0, no SIGKILL; a killed service alive again and",
        "groups flowing through its new process within 5 s.",
        "",
        "| process | SIGTERM to exit, s | exit statuses |",
        "| --- | --- | --- |",
    ]
    for n in names:
        stops = [r["stops"][n] for r in every if n in r["stops"]]
        hows = sorted({s["how"] for s in stops})
        lines.append(f"| {n} | {_fmt([s['seconds'] for s in stops])} | {', '.join(hows)} |")
    sigkills = sum(r["stop_sh"]["sigkill"] for r in every)
    lines += [
        "",
        f"`deploy/stop.sh` exit status {sorted({r['stop_sh']['rc'] for r in every})}, SIGKILL needed in {sigkills} of "
        f"{len(every)} rounds, {_fmt([r['stop_sh']['seconds'] for r in every])} s in all.",
        "",
        "| killed (SIGKILL) | alive again, spare | groups again, spare | alive again, cold | groups again, cold | `restarts` |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for n in SERVICES:
        warm = [r["restarts"][n] for r in spares if n in r["restarts"]]
        fresh = [r["restarts"][n] for r in cold if n in r["restarts"]]
        counts = sorted({str(x["restarts"]) for x in warm + fresh})
        lines.append(
            f"| {n} | {_fmt([x['alive_s'] for x in warm])} | {_fmt([x['groups_s'] for x in warm])} "
            f"| {_fmt([x['alive_s'] for x in fresh])} | {_fmt([x['groups_s'] for x in fresh])} | {', '.join(counts)} |"
        )
    loads = [x for r in every for x in r.get("load_1min", [])]
    if loads:
        lines += [
            "",
            f"The machine (2 cores, shared with other jobs) had a 1-minute load average of {min(loads):.1f}-{max(loads):.1f} "
            "during these rounds. A cold restart is mostly Python imports and model loading (torch, and scikit-learn with "
            "scipy for the grouper), so its time grows with the load; a spare has done all that before the kill.",
        ]
    grouper = [r["restarts"]["grouper"] for r in every if "grouper" in r["restarts"]]
    if grouper:
        before = [g.get("history_from_before_kill", 0) for g in grouper]
        total = [g.get("history_after_restart", 0) for g in grouper]
        lines += [
            "",
            f"Right after the grouper's restart `?last=100` returned {min(total)}-{max(total)} results, {min(before)}-"
            f"{max(before)} of them from the killed process (reloaded from its history file in the run folder).",
        ]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.bench_supervision", description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3, help="rounds with warm standby spares (default %(default)s)")
    parser.add_argument("--cold-rounds", type=int, default=2, help="rounds with GROWL_SPARES=0 (default %(default)s)")
    parser.add_argument("--json", type=Path, default=None, help="write the measurements here")
    args = parser.parse_args(argv)
    data = supervision_data(args.rounds, args.cold_rounds)
    if args.json:
        args.json.write_text(json.dumps(data, indent=1))
    print(supervision_section(data))
    return 0


if __name__ == "__main__":
    sys.exit(main())
