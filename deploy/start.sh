#!/usr/bin/env bash
# Start the pipeline on this machine: a Python Zenoh router, the detector, orientation and grouper
# services, and optionally the demo camera. Each process runs in the background with its log and
# pid file in $GROWL_RUN_DIR; `deploy/stop.sh` stops them (by pid). Returns once every started
# service holds its liveliness token (python -m common.health --wait ...).
#
#   deploy/start.sh [--demo] [--no-router] [--only detector,orientation,grouper] [-- extra demo flags]
#
# Settings (environment; defaults in brackets):
#   GROWL_PORT [7447]        router port on 127.0.0.1 (ignored with --no-router if GROWL_CONNECT is set)
#   GROWL_CONNECT            router endpoint(s) the services use [tcp/127.0.0.1:$GROWL_PORT]
#   GROWL_ROUTER_LISTEN      router listen endpoint(s) [tcp/127.0.0.1:$GROWL_PORT]; robot: tcp/0.0.0.0:7447
#   GROWL_NS [growl], GROWL_ROBOT [robot]   key namespace and robot id
#   GROWL_DETECTOR_BACKEND [depth], GROWL_DETECTOR_MODEL, GROWL_ORIENTATION_MODEL, GROWL_ORIENTATION_RUNTIME [torch], GROWL_METHOD [growl],
#   GROWL_GROUPER_MODEL      models/backends (empty = bundled defaults)
#   GROWL_DEMO_RATE [10]     demo camera frames per second
#   GROWL_RUN_DIR [${TMPDIR:-/tmp}/growl-$USER]   logs and pid files
#   GROWL_PYTHON [.venv/bin/python, created by deploy/ensure_venv.sh when missing]
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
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
    -h|--help) sed -n '2,20p' "$0"; exit 0 ;;
    *) echo "start.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done
mkdir -p "$RUN"

launch() {  # name, command...
  local name=$1; shift
  if [ -f "$RUN/$name.pid" ] && kill -0 "$(cat "$RUN/$name.pid")" 2>/dev/null; then
    echo "start.sh: $name already running (pid $(cat "$RUN/$name.pid")); run deploy/stop.sh first" >&2; exit 1
  fi
  "$@" >"$RUN/$name.log" 2>&1 &
  echo $! >"$RUN/$name.pid"
  echo "started $name (pid $!, log $RUN/$name.log)"
}

if [ "$ROUTER" = 1 ]; then
  launch router "$PY" -m common.router --listen "$ROUTER_LISTEN"
  for _ in $(seq 100); do  # the router prints one line once it listens
    grep -q "router listening" "$RUN/router.log" 2>/dev/null && break
    kill -0 "$(cat "$RUN/router.pid")" 2>/dev/null || { echo "start.sh: the router failed:" >&2; cat "$RUN/router.log" >&2; exit 1; }
    sleep 0.1
  done
fi
IFS=',' read -r -a SERVICES <<<"$ONLY"
for svc in "${SERVICES[@]}"; do
  case "$svc" in
    detector|orientation|grouper) launch "$svc" "$PY" -m "services.$svc" ;;
    *) echo "start.sh: unknown service '$svc'" >&2; exit 2 ;;
  esac
done
if ! "$PY" -m common.health --wait "$ONLY" --timeout "${GROWL_START_TIMEOUT:-120}" >"$RUN/health.log" 2>&1; then
  echo "start.sh: not every service came up; see the logs in $RUN:" >&2
  cat "$RUN/health.log" >&2
  exit 1
fi
cat "$RUN/health.log"
if [ "$DEMO" = 1 ]; then
  launch demo "$PY" -m services.sources demo --rate "${GROWL_DEMO_RATE:-10}" "${DEMO_ARGS[@]}"
fi
