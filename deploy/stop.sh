#!/usr/bin/env bash
# Stop what deploy/start.sh started, by the pids it recorded: SIGTERM, then SIGKILL after 10 s.
# Sources first, the router last, so services see their inputs end cleanly.
set -uo pipefail
RUN=${GROWL_RUN_DIR:-${TMPDIR:-/tmp}/growl-${USER:-user}}
for name in watch demo replay grouper orientation detector router; do
  f="$RUN/$name.pid"
  [ -f "$f" ] || continue
  pid=$(cat "$f")
  if kill -0 "$pid" 2>/dev/null; then
    kill -TERM "$pid" 2>/dev/null
    for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    if kill -0 "$pid" 2>/dev/null; then echo "stop.sh: $name (pid $pid) ignored SIGTERM; killing"; kill -KILL "$pid"; fi
    echo "stopped $name (pid $pid)"
  fi
  rm -f "$f"
done
