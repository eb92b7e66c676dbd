#!/usr/bin/env bash
# The whole pipeline on embedded defaults: a local Python router, the detector (depth backend),
# the orientation service (bundled model), the grouper (bundled GROWL model) and the demo camera
# (a synthetic RGB-D world where people walk in, join groups and leave). Prints the groups as they change,
# with the running Setti F1 against the synthetic truth, keeps refreshing a picture, and serves the
# live view (python -m services.grouper view) at the address it prints, e.g. http://127.0.0.1:8090/.
#
#   deploy/demo.sh [--duration S] [--picture PATH] [--rate FPS] [--seed N] [--world continuous|scenes]
#                  [--robot-motion none|turn:DEG_S|sweep:DEG_S:AMPLITUDE_DEG|path:X,Y,YAW;X,Y,YAW[@M_S]]
#                  [--view-port PORT (default 8090, env GROWL_VIEW_PORT) | --no-view]
#
# Ctrl-C (or --duration) stops everything it started.
set -euo pipefail
cd "$(dirname "$0")/.."
DURATION=""; PICTURE=${GROWL_PICTURE:-demo_groups.png}; RATE=${GROWL_DEMO_RATE:-10}; SOURCE_ARGS=()
VIEW_PORT=${GROWL_VIEW_PORT:-8090}
while [ $# -gt 0 ]; do
  case "$1" in
    --duration) DURATION="$2"; shift ;;
    --picture) PICTURE="$2"; shift ;;
    --rate) RATE="$2"; shift ;;
    --seed|--world|--robot-motion) SOURCE_ARGS+=("$1" "$2"); shift ;;
    --view-port) VIEW_PORT="$2"; shift ;;
    --no-view) VIEW_PORT="" ;;
    -h|--help) sed -n '2,12p' "$0"; exit 0 ;;
    *) echo "demo.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done
export GROWL_RUN_DIR=${GROWL_RUN_DIR:-${TMPDIR:-/tmp}/growl-demo-${USER:-user}}
export GROWL_DEMO_RATE=$RATE
export GROWL_CONNECT=${GROWL_CONNECT:-tcp/127.0.0.1:${GROWL_PORT:-7447}}
# first run on a fresh machine: creates .venv and installs the project (deploy/ensure_venv.sh)
PY=${GROWL_PYTHON:-$(deploy/ensure_venv.sh)}
export GROWL_PYTHON=$PY
VIEW_PID=""
# the live view is not under the supervisor (deploy/stop.sh does not know it): stopped here, first
stop_view() {
  [ -n "$VIEW_PID" ] || return 0
  kill -TERM "$VIEW_PID" 2>/dev/null || true
  for _ in $(seq 50); do kill -0 "$VIEW_PID" 2>/dev/null || break; sleep 0.1; done
  kill -KILL "$VIEW_PID" 2>/dev/null || true
  rm -f "$GROWL_RUN_DIR/view.pid"
}
trap 'stop_view; deploy/stop.sh >/dev/null' EXIT
trap 'exit 130' INT TERM
deploy/start.sh
if [ -n "$VIEW_PORT" ]; then
  VIEW=(--port "$VIEW_PORT")
  # a demo that is killed outright must not leave the page's server behind for long
  [ -n "$DURATION" ] && VIEW+=(--duration "$(awk -v d="$DURATION" 'BEGIN { print d + 10 }')")
  "$PY" -m services.grouper view "${VIEW[@]}" >"$GROWL_RUN_DIR/view.log" 2>&1 &
  VIEW_PID=$!
  echo "$VIEW_PID" >"$GROWL_RUN_DIR/view.pid"
fi
WATCH=(--picture "$PICTURE")
[ -n "$DURATION" ] && WATCH+=(--duration "$DURATION")
# the watcher subscribes first, so the camera (which waits for a subscriber) starts right after
"$PY" -m services.grouper watch "${WATCH[@]}" &
echo $! >"$GROWL_RUN_DIR/watch.pid"
"$PY" -m services.sources demo --rate "$RATE" ${SOURCE_ARGS[@]+"${SOURCE_ARGS[@]}"} >"$GROWL_RUN_DIR/demo.log" 2>&1 &
echo $! >"$GROWL_RUN_DIR/demo.pid"
echo "picture: $PICTURE (refreshed every second)"
if [ -n "$VIEW_PID" ]; then
  # the server prints its address once it listens; the demo goes on without it if it cannot (port taken)
  for _ in $(seq 100); do
    grep -q '^view: http' "$GROWL_RUN_DIR/view.log" 2>/dev/null && break
    kill -0 "$VIEW_PID" 2>/dev/null || break
    sleep 0.1
  done
  URL=$(sed -n 's/^view: \(http[^ ]*\).*/\1/p' "$GROWL_RUN_DIR/view.log" 2>/dev/null | head -n 1)
  if [ -n "$URL" ]; then
    echo "view: $URL (live page: open it in a browser)"
  else
    echo "demo.sh: the live view did not start (see $GROWL_RUN_DIR/view.log); the demo goes on without it" >&2
  fi
fi
wait "$(cat "$GROWL_RUN_DIR/watch.pid")"
