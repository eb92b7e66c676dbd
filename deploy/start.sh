#!/usr/bin/env bash
# Start the pipeline on this machine: a Python Zenoh router, the detector, orientation and grouper
# services, and optionally the demo camera, all under one supervisor (common/runtime/supervisor.py):
# a process that dies is restarted with a bounded exponential back-off (0.5 s doubling to 30 s), the
# cause logged in $GROWL_RUN_DIR/supervisor.log. Each process has its log and pid file in
# $GROWL_RUN_DIR; `deploy/stop.sh` stops the supervisor, which stops them in order. Returns once
# every started service holds its liveliness token (python -m common.health --wait ...).
#
#   deploy/start.sh [--demo] [--no-router] [--only detector,orientation,grouper[,ros_bridge]] [-- extra demo flags]
#
# Settings (environment; defaults in brackets):
#   GROWL_PORT [7447]        router port on 127.0.0.1 (ignored with --no-router if GROWL_CONNECT is set)
#   GROWL_CONNECT            router endpoint(s) the services use [tcp/127.0.0.1:$GROWL_PORT]
#   GROWL_ROUTER_LISTEN      router listen endpoint(s) [tcp/127.0.0.1:$GROWL_PORT]; robot: tcp/0.0.0.0:7447
#   GROWL_NS [growl], GROWL_ROBOT [robot]   key namespace and robot id
#   GROWL_DETECTOR_BACKEND [depth], GROWL_DETECTOR_MODEL, GROWL_ORIENTATION_MODEL, GROWL_ORIENTATION_RUNTIME [torch], GROWL_METHOD [growl],
#   GROWL_GROUPER_MODEL      models/backends (empty = bundled defaults)
#   GROWL_DEMO_RATE [10]     demo camera frames per second
#   GROWL_RUN_DIR [${TMPDIR:-/tmp}/growl-$USER]   logs, pid files and the grouper's ?last=N history file
#   GROWL_STOP_TIMEOUT [5]   seconds the supervisor gives each process after SIGTERM before SIGKILL
#   GROWL_SPARES [1]         1: a warm standby spare of each service takes over at once when it dies
#                            (twice the memory); 0: a dead service is restarted cold (seconds of imports)
#   GROWL_PYTHON [.venv/bin/python, created by deploy/ensure_venv.sh when missing]
#   GROWL_ROS_OUT [0]        1: also start the ROS 2 output adapter (python -m services.ros_bridge: groups as
#                            CDR under ros/<robot>/; GROWL_ROS_PREFIX, GROWL_ROS_FRAME_NAMES e.g. robot=base_link)
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
case " $* " in *" -h "*|*" --help "*) sed -n '2,25p' "$0"; exit 0 ;; esac  # before any install below
PY=${GROWL_PYTHON:-$(deploy/ensure_venv.sh)}
RUN=${GROWL_RUN_DIR:-${TMPDIR:-/tmp}/growl-${USER:-user}}
PORT=${GROWL_PORT:-7447}
export GROWL_CONNECT=${GROWL_CONNECT:-tcp/127.0.0.1:$PORT}
ROUTER_LISTEN=${GROWL_ROUTER_LISTEN:-tcp/127.0.0.1:$PORT}
DEMO=0; ROUTER=1; ONLY="detector,orientation,grouper"; DEMO_ARGS=()
while [ $# -gt 0 ]; do
  case "$1" in
    --demo) DEMO=1 ;;
    --no-router) ROUTER=0 ;;
    --only) ONLY="$2"; shift ;;
    --) shift; DEMO_ARGS=("$@"); break ;;
    -h|--help) sed -n '2,25p' "$0"; exit 0 ;;
    *) echo "start.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done
mkdir -p "$RUN"
if [ "${GROWL_ROS_OUT:-0}" = 1 ] && [[ ",$ONLY," != *,ros_bridge,* ]]; then ONLY="$ONLY,ros_bridge"; fi

# a process that exited stays a zombie (kill -0 succeeds) until its parent reaps it: look at its state
alive() { local st; st=$(ps -o stat= -p "$1" 2>/dev/null) && [ -n "$st" ] && [ "${st:0:1}" != Z ]; }
if [ -f "$RUN/supervisor.pid" ] && alive "$(cat "$RUN/supervisor.pid")"; then
  echo "start.sh: already running (supervisor pid $(cat "$RUN/supervisor.pid")); run deploy/stop.sh first" >&2; exit 1
fi
export GROWL_HISTORY_DIR=${GROWL_HISTORY_DIR:-$RUN}  # the grouper keeps its ?last=N history there
PROGRAMS=()
q() { printf '%q ' "$@"; }  # one command line, quoted for the supervisor's shlex.split
if [ "$ROUTER" = 1 ]; then
  PROGRAMS+=(--program "router=$(q "$PY" -m common.router --listen "$ROUTER_LISTEN")" --ready "router=router listening")
fi
IFS=',' read -r -a SERVICES <<<"$ONLY"
for svc in "${SERVICES[@]}"; do
  case "$svc" in
    detector|orientation|grouper)
      PROGRAMS+=(--program "$svc=$(q "$PY" -m "services.$svc")" --ready "$svc=$svc ready")
      [ "${GROWL_SPARES:-1}" = 1 ] && PROGRAMS+=(--standby "$svc") ;;
    ros_bridge)  # no model to load: a cold restart takes about a second, so no warm spare
      PROGRAMS+=(--program "$svc=$(q "$PY" -m services.ros_bridge)" --ready "$svc=$svc ready") ;;
    *) echo "start.sh: unknown service '$svc'" >&2; exit 2 ;;
  esac
  [ "$ROUTER" = 1 ] && PROGRAMS+=(--after "$svc=router")
done
if [ "$DEMO" = 1 ]; then  # the camera starts once the services are ready (restarted like them if it dies)
  PROGRAMS+=(--program "demo=$(q "$PY" -m services.sources demo --rate "${GROWL_DEMO_RATE:-10}" "${DEMO_ARGS[@]}")")
  PROGRAMS+=(--after "demo=$ONLY")
fi
rm -f "$RUN/supervisor.stopped"
"$PY" -m common.runtime.supervisor --run-dir "$RUN" --stop-timeout "${GROWL_STOP_TIMEOUT:-5}" "${PROGRAMS[@]}" \
  >"$RUN/supervisor.log" 2>&1 &
echo $! >"$RUN/supervisor.pid"
NAMES=$([ "$ROUTER" = 1 ] && printf 'router,' || true)$ONLY$([ "$DEMO" = 1 ] && printf ',demo' || true)  # || true: set -e must not end the script here
echo "started the supervisor (pid $!, log $RUN/supervisor.log) of $NAMES; logs and pids in $RUN"
if [ "$ROUTER" = 1 ]; then
  for _ in $(seq 200); do  # the router prints one line once it listens
    grep -q "router listening" "$RUN/router.log" 2>/dev/null && break
    alive "$(cat "$RUN/supervisor.pid")" || { echo "start.sh: the supervisor failed:" >&2; cat "$RUN/supervisor.log" >&2; exit 1; }
    sleep 0.1
  done
fi
if ! "$PY" -m common.health --wait "$ONLY" --timeout "${GROWL_START_TIMEOUT:-120}" >"$RUN/health.log" 2>&1; then
  echo "start.sh: not every service came up; see the logs in $RUN (supervisor.log says what died):" >&2
  cat "$RUN/health.log" >&2
  exit 1
fi
cat "$RUN/health.log"
