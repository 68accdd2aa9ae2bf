#!/usr/bin/env bash
# The main job: sets up (scripts/setup.sh), then trains DDPG + HER + demonstrations on Diagonal Folding
# with the paper's configuration for 8 epochs (about 13 minutes on a 2-core CPU), and shows the result:
# the learning curve (runs/main/learning_curve.png), the best policy's success over 20 fresh episodes, and
# a video of it (runs/main/diagonal-fold.mp4). Running it again continues the run from its checkpoint.
# Extra arguments go to `dynacloth train` (e.g. --epochs 30 --seed 1).
# It trains on DiagonalFold-v0, the environment version its figures in the README were measured on.
# Updates use 2 torch threads where there are 2 cores: twice the update rate on an idle machine. Pass
# --torch-threads 1 if other work shares the cores (oversubscribed threads make updates far slower).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
VENV=${DYNACLOTH_VENV:-.venv}
RUN=runs/main/diagonal-fold-ddpg-demo-her
THREADS=$(( $(nproc) >= 2 ? 2 : 1 ))
"$VENV/bin/dynacloth" train --task dynacloth/DiagonalFold-v0 --method ddpg-demo-her --seed 0 --epochs 8 \
    --torch-threads "$THREADS" --out "$RUN" --resume "$@"
"$VENV/bin/dynacloth" plot "$RUN" --out runs/main --name learning_curve \
    --title "DiagonalFold-v0, DDPG + HER + demonstrations (paper configuration)"
"$VENV/bin/dynacloth" evaluate "$RUN" --episodes 20 --video runs/main/diagonal-fold.mp4 --video-episodes 2
