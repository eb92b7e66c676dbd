#!/usr/bin/env bash
# The project's tests: sets up the virtual environment if needed (deploy/ensure_venv.sh test),
# then runs the whole suite. Extra arguments go to pytest. This is what CI runs (.ci/run).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=$(deploy/ensure_venv.sh test)
exec "$PY" -m pytest -q "$@"
