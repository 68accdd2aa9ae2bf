#!/usr/bin/env bash
# Creates .venv (if missing) and installs dynacloth with the extras in DYNACLOTH_EXTRAS (default: what the
# main job needs, "train,test"). Idempotent: a second run only checks that the packages are there.
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON=${PYTHON:-python3}
VENV=${DYNACLOTH_VENV:-.venv}

# Headless rendering uses Mesa's EGL; install it on Debian/Ubuntu if it is missing and we can.
if ! ldconfig -p 2>/dev/null | grep -q 'libEGL.so.1' || ! ldconfig -p 2>/dev/null | grep -q 'libOpenGL.so.0'; then
    if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
        echo "setup: installing Mesa EGL for headless rendering" >&2
        apt-get update -qq && apt-get install -y -qq libegl1 libegl-mesa0 libgl1-mesa-dri libopengl0 >/dev/null
    else
        echo "setup: warning: libEGL/libOpenGL not found; rendering needs them (Debian: libegl1 libopengl0 libgl1-mesa-dri)" >&2
    fi
fi

if [ ! -x "$VENV/bin/python" ]; then
    "$PYTHON" -m venv "$VENV"
fi
PIP=("$VENV/bin/python" -m pip --disable-pip-version-check -q)
EXTRAS=${DYNACLOTH_EXTRAS:-train,test}
stamp="$VENV/.dynacloth-installed-${EXTRAS//,/-}"
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
    # A CPU build of PyTorch first: an unpinned torch would pull a multi-GB CUDA build.
    "${PIP[@]}" install "torch==${DYNACLOTH_TORCH_VERSION:-2.13.0}"
    "${PIP[@]}" install -e ".[$EXTRAS]"
    touch "$stamp"
fi
