#!/usr/bin/env bash
# Creates .venv (if missing) and installs dynacloth with the extras in DYNACLOTH_EXTRAS (default: what the
# main job needs, "train,test"). Idempotent: a second run only checks that the packages are there.
#
# PyTorch is installed first, with the pip arguments in DYNACLOTH_TORCH_SPEC (default "torch==2.13.0";
# DYNACLOTH_TORCH_VERSION, if set, changes only the version). Which build that gives depends on pip's
# configuration: where pip is set up with a local CPU wheel it is that CPU build, elsewhere PyPI's default,
# a multi-GB CUDA build. To force the CPU build anywhere:
#   DYNACLOTH_TORCH_SPEC="torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu" bash scripts/setup.sh
# (the spec is split on spaces into pip arguments). Torch is installed only when the stamp below is missing
# or older than pyproject.toml; delete "$VENV"/.dynacloth-installed-* to reinstall with another spec.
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
TORCH_SPEC=${DYNACLOTH_TORCH_SPEC:-torch==${DYNACLOTH_TORCH_VERSION:-2.13.0}}
stamp="$VENV/.dynacloth-installed-${EXTRAS//,/-}"
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
    # PyTorch first, pinned, so that installing dynacloth does not pull in another torch build.
    read -r -a TORCH_ARGS <<< "$TORCH_SPEC"
    echo "setup: installing PyTorch with: pip install ${TORCH_SPEC}" >&2
    "${PIP[@]}" install "${TORCH_ARGS[@]}"
    "${PIP[@]}" install -e ".[$EXTRAS]"
    touch "$stamp"
elif [ -n "${DYNACLOTH_TORCH_SPEC:-}" ]; then
    echo "setup: $VENV is already set up, DYNACLOTH_TORCH_SPEC is not applied (delete $stamp to reinstall)" >&2
fi
