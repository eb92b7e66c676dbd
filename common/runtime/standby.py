"""Warm standby: a spare service process that has loaded everything and waits to take over.

A cold restart of the orientation service or the grouper is mostly Python imports and model
loading (torch, scikit-learn and scipy: 3-5 s of CPU, measured at 11-19 s on this shared 2-core
machine under load, benchmarks/bench_supervision.py), far over the 5 s a robot may go without
groups. So the supervisor (supervisor.py, ``Program.standby``) keeps one spare per service: started
with ``GROWL_STANDBY=1``, the spare runs its service up to the point where the model is loaded and
warmed up, then blocks here, before opening its Zenoh session, until the supervisor writes one JSON
line on its stdin (``{"restarts": n, "last_exit": "..."}``) when the active process has died. The
spare then becomes the service: it opens its session and declares its liveliness token as any fresh
start does (its incarnation and start time are those of the activation).

A spare that reads end-of-file (the supervisor is gone or stopping it) or gets SIGTERM/SIGINT
while it loads or waits exits at once with status 0: :func:`leave_on_signals` is installed when
this module is imported (by common/runtime/service.py, which every service imports first), since a
spare has nothing to close before activation. Outside a supervisor (no ``GROWL_STANDBY``) none of
this does anything.
"""

from __future__ import annotations

import json
import logging
import os
import signal
import sys
from typing import Any

from common.runtime.supervisor import LAST_EXIT_ENV, RESTARTS_ENV, STANDBY_ENV


def _leave(*_: Any) -> None:
    logging.shutdown()
    os._exit(0)  # nothing opened yet: no session to close, and no interpreter teardown to wait for


def leave_on_signals() -> dict[int, Any]:
    """In a spare, SIGTERM/SIGINT end the process with status 0; the previous handlers."""
    return {sig: signal.signal(sig, _leave) for sig in (signal.SIGTERM, signal.SIGINT)}


def await_activation(name: str, log: logging.Logger) -> None:
    """Return at once, or (in a standby spare) once the supervisor activates this process."""
    if os.environ.get(STANDBY_ENV) != "1":
        return
    leave_on_signals()
    log.info("%s: standby spare (pid %d) loaded; waiting for the supervisor to activate it", name, os.getpid())
    line = sys.stdin.readline()
    if not line:
        _leave()
    try:
        order = json.loads(line)
        restarts, last_exit = int(order["restarts"]), str(order["last_exit"])
    except (ValueError, KeyError, TypeError) as exc:
        log.error("%s: standby spare got an unreadable activation %r (%s); exiting", name, line[:200], exc)
        logging.shutdown()
        os._exit(3)
    for sig in (signal.SIGTERM, signal.SIGINT):  # the service's own handlers come with its runtime
        signal.signal(sig, signal.SIG_DFL)
    os.environ[RESTARTS_ENV] = str(restarts)
    os.environ[LAST_EXIT_ENV] = last_exit
    del os.environ[STANDBY_ENV]
    log.info("%s: standby spare (pid %d) activated, restart %d after %s", name, os.getpid(), restarts, last_exit)


if os.environ.get(STANDBY_ENV) == "1":
    leave_on_signals()
