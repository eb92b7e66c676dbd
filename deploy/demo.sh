#!/usr/bin/env bash
# The whole pipeline on embedded defaults: a local Python router, the detector (depth backend),
# the orientation service (bundled model), the grouper (bundled GROWL model) and the demo camera
# (a synthetic RGB-D world where people walk in, join groups and leave). Prints the groups as they change,
# with the running Setti F1 against the synthetic truth, and keeps refreshing a picture.
#
#   deploy/demo.sh [--duration S] [--picture PATH] [--rate FPS] [--seed N] [--world continuous|scenes]
#                  [--robot-motion none|turn:DEG_S|sweep:DEG_S:AMPLITUDE_DEG|path:X,Y,YAW;X,Y,YAW[@M_S]]
#
# Ctrl-C (or --duration) stops everything it started.
set -euo pipefail
cd "$(dirname "$0")/.."
DURATION=""; PICTURE=${GROWL_PICTURE:-demo_groups.png}; RATE=${GROWL_DEMO_RATE:-10}; SOURCE_ARGS=()
while [ $# -gt 0 ]; do
  case "$1" in
    --duration) DURATION="$2"; shift ;;
    --picture) PICTURE="$2"; shift ;;
    --rate) RATE="$2"; shift ;;
    --seed|--world|--robot-motion) SOURCE_ARGS+=("$1" "$2"); shift ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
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
trap 'deploy/stop.sh >/dev/null' EXIT
trap 'exit 130' INT TERM
deploy/start.sh
WATCH=(--picture "$PICTURE")
[ -n "$DURATION" ] && WATCH+=(--duration "$DURATION")
# the watcher subscribes first, so the camera (which waits for a subscriber) starts right after
"$PY" -m services.grouper watch "${WATCH[@]}" &
echo $! >"$GROWL_RUN_DIR/watch.pid"
"$PY" -m services.sources demo --rate "$RATE" ${SOURCE_ARGS[@]+"${SOURCE_ARGS[@]}"} >"$GROWL_RUN_DIR/demo.log" 2>&1 &
echo $! >"$GROWL_RUN_DIR/demo.pid"
echo "picture: $PICTURE (refreshed every second)"
wait "$(cat "$GROWL_RUN_DIR/watch.pid")"
