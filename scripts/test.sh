#!/usr/bin/env bash
# Sets up (scripts/setup.sh) and runs the default test suite; extra arguments go to pytest.
# Test files are spread over one pytest-xdist worker per logical CPU (DYNACLOTH_TEST_WORKERS=N to choose,
# 0 to run them in this process); a file's tests stay on one worker, so its module fixtures are built once.
# The tests also exercise the optional extras: Ray (sweeps), Minari (dataset export) and MuJoCo Warp (the
# warp backend, on Warp's CPU device; its kernels compile on first use, about a minute, then are cached)
# and PyBullet (the peer benchmark).
set -euo pipefail
cd "$(dirname "$0")/.."
DYNACLOTH_EXTRAS=${DYNACLOTH_EXTRAS:-train,test,ray,minari,warp,peer} bash scripts/setup.sh
VENV=${DYNACLOTH_VENV:-.venv}
"$VENV/bin/python" -m ruff check dynacloth tests benchmarks scripts
exec "$VENV/bin/python" -m pytest -n "${DYNACLOTH_TEST_WORKERS:-logical}" --dist loadfile "$@"
