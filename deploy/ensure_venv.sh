#!/usr/bin/env bash
# Make sure a virtual environment with this project installed exists, then print its python.
#   deploy/ensure_venv.sh [EXTRA]      e.g. "test" for the test tools
# The venv lives at $GROWL_VENV (default .venv in the repository root). It is created with
# python3.11 (the pinned torch==2.13.0 CPU build is for 3.11) and reused when already complete.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${GROWL_VENV:-.venv}
EXTRA=${1:-}
SPEC="."
[ -n "$EXTRA" ] && SPEC=".[$EXTRA]"
STAMP="$VENV/.growl-installed${EXTRA:+-$EXTRA}"
if [ ! -x "$VENV/bin/python" ]; then
  PYTHON=$(command -v python3.11 || command -v python3)
  echo "creating $VENV with $PYTHON ..." >&2
  "$PYTHON" -m venv "$VENV"
fi
if [ ! -f "$STAMP" ] || [ pyproject.toml -nt "$STAMP" ]; then
  echo "installing the project into $VENV (first run takes a few minutes) ..." >&2
  "$VENV/bin/python" -m pip install --quiet --upgrade pip >&2
  "$VENV/bin/python" -m pip install --quiet -e "$SPEC" >&2
  touch "$STAMP"
fi
echo "$(cd "$VENV" && pwd)/bin/python"
