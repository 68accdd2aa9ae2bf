#!/usr/bin/env bash
# Sets up (scripts/setup.sh) and runs the default test suite; extra arguments go to pytest.
# The tests also exercise the optional extras: Ray (sweeps) and Minari (dataset export).
set -euo pipefail
cd "$(dirname "$0")/.."
DYNACLOTH_EXTRAS=${DYNACLOTH_EXTRAS:-train,test,ray,minari} bash scripts/setup.sh
VENV=${DYNACLOTH_VENV:-.venv}
"$VENV/bin/python" -m ruff check dynacloth tests benchmarks scripts
exec "$VENV/bin/python" -m pytest "$@"
