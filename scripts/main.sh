#!/usr/bin/env bash
# The main job: sets up (scripts/setup.sh), then trains DDPG + HER + demonstrations on Diagonal Folding
# (DiagonalFold-v2) with the paper's configuration for EPOCHS epochs, and shows the result: the learning
# curve (runs/main/learning_curve.png), the best policy's success over 20 fresh episodes, and a video of
# it (runs/main/diagonal-fold.mp4). Running it again continues the run from its checkpoint.
# Extra arguments go to `dynacloth train` (e.g. --epochs 30 --seed 1).
# One torch thread learns while a second process plays the next episode (DDPGConfig.overlap_collection):
# both cores are busy, and other work on the machine takes only its share.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
VENV=${DYNACLOTH_VENV:-.venv}
RUN=runs/main/diagonal-fold-v2-ddpg-demo-her
EPOCHS=${DYNACLOTH_MAIN_EPOCHS:-10}
"$VENV/bin/dynacloth" train --task dynacloth/DiagonalFold-v2 --method ddpg-demo-her --seed 0 --epochs "$EPOCHS" \
    --out "$RUN" --resume "$@"
"$VENV/bin/dynacloth" plot "$RUN" --out runs/main --name learning_curve \
    --title "DiagonalFold-v2, DDPG + HER + demonstrations (paper configuration)"
# --no-progress, given for training, quiets the evaluation's progress bar too.
QUIET=()
for arg in "$@"; do [[ "$arg" == --no-progress ]] && QUIET=(--no-progress); done
"$VENV/bin/dynacloth" evaluate "$RUN" --episodes 20 --video runs/main/diagonal-fold.mp4 --video-episodes 2 \
    "${QUIET[@]}"
