#!/usr/bin/env bash
# Train the study runs that the README's figures still need, one at a time, in the order of docs/results-v2.md
# ("The plan for the remaining runs"), a step of three seeds seed by seed (the studies' steps run by run);
# evaluate each finished one on 100 fresh episodes from seed 500 (scripts/evaluate_runs.py: the best policy;
# for the headline ddpg-demo-her runs also the last and the `dynacloth select`ed one), and copy its small
# files (with its last policy) into results/sweeps (commit them). The copies in results/sweeps are evaluated
# the same way, so a run that finished on a machine now gone is evaluated from its copy. Every step skips
# finished runs (here or under results/sweeps) and resumes unfinished ones from their checkpoints, and the
# evaluations skip what is recorded, so running this again continues where a killed one stopped. Runs parked
# in results/parked (scripts/park_runs.py, for a machine that will not outlive a run) are restored into
# runs/sweeps first; a finished run's parked copy is removed.
#
#   bash scripts/continue_runs.sh            # everything, in order
#   bash scripts/continue_runs.sh --dry-run  # each step's runs and their state; trains nothing
set -euo pipefail
cd "$(dirname "$0")/.."
dynacloth=${DYNACLOTH:-.venv/bin/dynacloth}
python=${PYTHON:-.venv/bin/python}
extra=("$@")

dry_run() {  # whether this invocation only lists the steps' runs
  [[ " ${extra[*]} " == *" --dry-run "* ]]
}

sweep_name() {  # sweep_name SWEEP_FILE: its name field, the folder its runs go under
  sed -n 's/^name = "\(.*\)"/\1/p' "$1"
}

step() {  # step SWEEP_FILE [EVALUATE_RUNS_OPTION ...] -- [--only FIELD=VALUE ...]
  local file=$1
  shift
  local evaluation=()
  while [[ $1 != -- ]]; do evaluation+=("$1"); shift; done
  shift
  local name
  name=$(sweep_name "$file")
  echo "== $file $*"
  "$dynacloth" sweep "$file" --engine local --out runs/sweeps --kept results/sweeps --no-progress "$@" \
    "${extra[@]}"
  if dry_run; then
    return
  fi
  # A fresh machine's sweep writes only its summary here when every run is kept: nothing to evaluate.
  if [[ -n $(find "runs/sweeps/$name" -name progress.csv -print -quit 2>/dev/null) ]]; then
    "$python" scripts/evaluate_runs.py "runs/sweeps/$name" "${evaluation[@]}"
    # Without the candidates' epoch policies: a run to be selected from is selected above, before it is
    # kept, and the others (the studies') never are.
    "$python" scripts/keep_runs.py "runs/sweeps/$name" "results/sweeps/$name" --finished --last \
      --no-candidates
    "$python" scripts/park_runs.py park "runs/sweeps/$name" "results/parked/$name"
  fi
  evaluate_kept "$name" "${evaluation[@]}"
}

evaluate_kept() {  # evaluate_kept SWEEP_NAME [EVALUATE_RUNS_OPTION ...]
  # The kept copies too: a run that finished on another machine has only its copy here.
  local name=$1
  shift
  if [[ -d results/sweeps/$name ]]; then
    "$python" scripts/evaluate_runs.py "results/sweeps/$name" "$@"
  fi
}

runs_to_train() {  # runs_to_train SWEEP_FILE [--only FIELD=VALUE ...]: the runs not yet kept, in the sweep's order
  "$dynacloth" sweep "$1" --engine local --out runs/sweeps --kept results/sweeps --dry-run "${@:2}" |
    awk -F'|' 'NR > 2 && NF > 7 { gsub(/ /, "", $2); state = $7; gsub(/^ +| +$/, "", state);
                                  if (state != "finished, kept") print $2 }'
}

seeds() {  # seeds "SEED ..." SWEEP_FILE [EVALUATE_RUNS_OPTION ...] -- [--only FIELD=VALUE ...]
  # The step once a seed, so that a run is evaluated and its small files kept when its seed's runs
  # finish, not when the step's do.
  local seed list=$1
  shift
  for seed in $list; do
    step "$@" --only "seed=$seed"
  done
}

selected_solves_more() {  # selected_solves_more RUN_DIR RATE: its selected policy beat RATE on the 100 fresh episodes
  "$python" - "$1" "$2" <<'PY'
import sys

from dynacloth.training.evaluation_log import policy_evaluation

entry = policy_evaluation(sys.argv[1], "selected_policy.pt")  # noise-free, on the most episodes
sys.exit(0 if entry and entry["seed"] == 500 and entry["success_rate"] > float(sys.argv[2]) else 1)
PY
}

more_demos() {  # more_demos TASK RATE: demos-v2 seed 0 of TASK, then seeds 1 and 2 if its selected policy beat RATE
  seeds "0" experiments/demos-v2.toml "${headline[@]}" -- --only "task=$1"
  if dry_run || selected_solves_more "results/sweeps/demos-v2/$1/ddpg-demo-her/p8/s0" "$2"; then
    seeds "1 2" experiments/demos-v2.toml "${headline[@]}" -- --only "task=$1"
  fi
}

each_seed() {  # each_seed SWEEP_FILE ...: seeds 0, 1 and 2 (every sweep file here has those three)
  seeds "0 1 2" "$@"
}

each_run() {  # each_run SWEEP_FILE [EVALUATE_RUNS_OPTION ...] -- [--only FIELD=VALUE ...]
  # Seeds 0, 1 and 2 in turn, and each of a seed's runs on its own, in the sweep's order (no grid fields):
  # a run is evaluated and its small files kept when it finishes, not when its seed's other runs do (a
  # study's seed is up to eight runs, 15 hours or more).
  local file=$1 seed run task method points rest
  shift
  local evaluation=()
  while [[ $1 != -- ]]; do evaluation+=("$1"); shift; done
  shift
  local only=("$@") runs name
  name=$(sweep_name "$file")
  for seed in 0 1 2; do
    if dry_run; then
      step "$file" "${evaluation[@]}" -- "${only[@]}" --only "seed=$seed"
      continue
    fi
    # Read whole before the first run starts: a run's commands must not read the list on standard input.
    mapfile -t runs < <(runs_to_train "$file" "${only[@]}" --only "seed=$seed")
    for run in "${runs[@]}"; do
      IFS=/ read -r task method points rest <<<"$run"
      step "$file" "${evaluation[@]}" -- "${only[@]}" --only "task=$task" --only "method=$method" \
        --only "observed_points=${points#p}" --only "seed=$seed"
    done
    if ((${#runs[@]} == 0)); then  # each step above evaluates the kept copies; without one, do it here
      evaluate_kept "$name" "${evaluation[@]}"
    fi
  done
}

# The steps are one function, read whole before it runs: editing this file while it runs (bash reads a
# script as it goes) cannot change what a running copy does next.
main() {
  if ! dry_run; then
    "$python" scripts/park_runs.py restore results/parked runs/sweeps
  fi

  # 1-2. The headline: ddpg-demo-her on both v2 folding tasks, seeds 0 and 1, then DiagonalFold's seed 2.
  headline=(--method ddpg-demo-her --last --select)
  step experiments/ablation-v2.toml "${headline[@]}" -- --only method=ddpg-demo-her --only seed=0,1
  step experiments/ablation-v2.toml "${headline[@]}" -- --only method=ddpg-demo-her --only seed=2 \
    --only task=diagonal-fold
  # 3. SidewaysFold-v2 without the random actions that spoil its training swings: with the paper's
  #    configuration its target is out of reach after seeds 0 and 1 (docs/results-v2.md). Seeds 0 and 1
  #    chose policies that solve 0.68 and 0.70, so this option's median is below 0.8 too whatever seed 2
  #    does: its seed 2 waits until the studies are done (step 11).
  seeds "0 1" experiments/exploration-v2.toml "${headline[@]}" -- --only task=sideways-fold
  # 4. SidewaysFold-v2's seed 2 with the paper's configuration, for the studies.
  step experiments/ablation-v2.toml "${headline[@]}" -- --only method=ddpg-demo-her --only seed=2
  # 5. Without the grip in the action penalty: DiagonalFold-v2's policies let go of the corner on the
  #    goal and the fold pushes it off (docs/results-v2.md).
  each_seed experiments/grip-v2.toml "${headline[@]}" --
  # 6. DiagonalFold-v2 without the random actions. Seeds 0 and 1 chose policies that solve 0.78 and 0.86,
  #    so this option's median is below 0.9 whatever seed 2 does: its seed 2 waits (step 12).
  seeds "0 1" experiments/exploration-v2.toml "${headline[@]}" -- --only task=diagonal-fold
  # 7. More demonstrations: SidewaysFold-v2 with 100 instead of the paper's 20, whose training episodes add
  #    few swings of their own (docs/results-v2.md); seed 0 first, the others if it helps.
  #    The rule, set before seed 0 had finished: seeds 1 and 2 follow if seed 0's selected policy solves
  #    more of the 100 fresh episodes than the paper's configuration's seed 0 (0.77).
  more_demos sideways-fold 0.77
  # 7b. DiagonalFold-v2 with 100 demonstrations, after SidewaysFold-v2's seed 0 gained from them (0.91
  #     against 0.77). The rule, set before it started: seeds 1 and 2 follow if seed 0's selected policy
  #     solves more of the 100 fresh episodes than the paper's configuration's seed 0 (0.89).
  more_demos diagonal-fold 0.89
  # 8. The v2 ablation's other methods.
  each_run experiments/ablation-v2.toml --
  # 9. The v2 observation study (4 and 12 points; its 8-point runs are the ablation's).
  each_run experiments/observation-v2.toml --
  # 10. Placing (unchanged in v2): the v1 ablation and observation study.
  each_run experiments/ablation.toml -- --only task=place-on-table
  each_run experiments/observation.toml -- --only task=place-on-table
  # 11. The third seed of step 3.
  step experiments/exploration-v2.toml "${headline[@]}" -- --only task=sideways-fold --only seed=2
  # 12. The third seed of step 6.
  step experiments/exploration-v2.toml "${headline[@]}" -- --only task=diagonal-fold --only seed=2
}

main
exit
