#!/usr/bin/env bash
# Stop what deploy/start.sh started. SIGTERM to its supervisor, which stops every process it keeps
# running in reverse start order (sources first, the router last; SIGKILL only for one still there
# GROWL_STOP_TIMEOUT s after its SIGTERM) and reports each one's exit and stop time, printed here.
# Then processes with a pid file that no supervisor owns (deploy/demo.sh's watcher and camera, or
# leftovers of a supervisor that was itself killed) get SIGTERM, and SIGKILL only after
# GROWL_STOP_WAIT s. Exit status 1 when anything needed SIGKILL or would not go.
set -uo pipefail
RUN=${GROWL_RUN_DIR:-${TMPDIR:-/tmp}/growl-${USER:-user}}
WAIT=${GROWL_STOP_WAIT:-5}
# an exited process stays a zombie (and kill -0 succeeds) until its parent reaps it: look at its state
alive() { local st; st=$(ps -o stat= -p "$1" 2>/dev/null) && [ -n "$st" ] && [ "${st:0:1}" != Z ]; }
now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.2f", b - a }'; }
STATUS=0

# wait_gone PID SECONDS: 0 once PID has exited, 1 if it is still there after SECONDS
wait_gone() {
  local deadline; deadline=$(awk -v a="$(now)" -v s="$2" 'BEGIN { printf "%.3f", a + s }')
  while alive "$1"; do
    awk -v a="$(now)" -v d="$deadline" 'BEGIN { exit !(a < d) }' || return 1
    sleep 0.05
  done
}

f="$RUN/supervisor.pid"
if [ -f "$f" ]; then
  pid=$(cat "$f")
  if alive "$pid"; then
    t0=$(now)
    kill -TERM "$pid" 2>/dev/null
    # the supervisor gives each of its (at most 6) processes GROWL_STOP_TIMEOUT s, one after the other
    if wait_gone "$pid" $((6 * ${GROWL_STOP_TIMEOUT:-5} + 5)); then
      echo "stopped the supervisor (pid $pid) in $(elapsed "$t0") s:"
      [ -f "$RUN/supervisor.stopped" ] && sed 's/^/  /' "$RUN/supervisor.stopped"
      grep -q "SIGKILL" "$RUN/supervisor.stopped" 2>/dev/null && STATUS=1
    else
      echo "stop.sh: the supervisor (pid $pid) is still running; killing it" >&2
      kill -KILL "$pid" 2>/dev/null; STATUS=1
    fi
  fi
  rm -f "$f"
fi
for name in watch demo replay ros_bridge grouper orientation detector router; do
  f="$RUN/$name.pid"
  [ -f "$f" ] || continue
  pid=$(cat "$f")
  if alive "$pid"; then
    t0=$(now)
    kill -TERM "$pid" 2>/dev/null
    if wait_gone "$pid" "$WAIT"; then
      echo "stopped $name (pid $pid) in $(elapsed "$t0") s"
    else
      echo "stop.sh: $name (pid $pid) still running $WAIT s after SIGTERM; killing it" >&2
      kill -KILL "$pid" 2>/dev/null; STATUS=1
    fi
  fi
  rm -f "$f"
done
exit $STATUS
