#!/usr/bin/env bash
# The main job: sets up (scripts/setup.sh), then trains DDPG + HER + demonstrations on Diagonal Folding
# with a laptop-sized configuration (about 10 minutes on a 2-core CPU), and shows the result: the
# learning curve (runs/main/learning_curve.png), the best policy's success over 20 fresh episodes, and a
# video of it (runs/main/diagonal-fold.mp4). Running it again continues the run from its checkpoint.
# Extra arguments go to `dynacloth train` (e.g. --epochs 30 --seed 1).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
VENV=${DYNACLOTH_VENV:-.venv}
RUN=runs/main/diagonal-fold-ddpg-demo-her
# Laptop-sized networks and batches: 3 x 256 layers and 256-transition batches make an update about 4x
# cheaper than the paper's 4 x 256 and 1024; the schedule (20 cycles x 40 updates per epoch) is the paper's.
"$VENV/bin/dynacloth" train --task diagonal-fold --method ddpg-demo-her --seed 0 --epochs 12 \
    --out "$RUN" --resume --set hidden_layers=3 batch_size=256 demo_batch_size=32 "$@"
"$VENV/bin/dynacloth" plot "$RUN" --out runs/main --name learning_curve \
    --title "DiagonalFold, DDPG + HER + demonstrations (laptop configuration)"
"$VENV/bin/dynacloth" evaluate "$RUN" --episodes 20 --video runs/main/diagonal-fold.mp4 --video-episodes 2
