#!/usr/bin/env bash
# Sets up (scripts/setup.sh), then plays the reference swing of each task and writes a video per task
# to runs/main/. Extra arguments go to every `dynacloth rollout` call (e.g. --episodes 5).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
VENV=${DYNACLOTH_VENV:-.venv}
mkdir -p runs/main
for task in diagonal-fold sideways-fold place-on-table; do
    "$VENV/bin/dynacloth" rollout --task "$task" --policy swing --episodes 2 \
        --video "runs/main/$task.mp4" "$@"
done
