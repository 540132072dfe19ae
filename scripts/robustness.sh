#!/usr/bin/env bash
# Robustness of a model against changes of the world it never saw: the evaluation
# sweep (the model against motion copying) once unperturbed and once per perturbation
# (`simbench sweep --perturb`), then one table of every run's rates and whether the
# model stays at least as successful as motion copying at every height.
#
#   on one machine:      scripts/robustness.sh
#   as a SLURM array:    sbatch --array=0-7 scripts/robustness.sh   (from the checkout; one perturbation per
#                        task, SLURM_ARRAY_TASK_ID picks it), then: scripts/robustness.sh report
#
# Settings (environment): PERTURBATIONS (space-separated specs, "none" for the shipped
# world; default: the eraser's friction and stiffness ±20 %, the rotor inertia and the
# joint friction +50 %, and all four at their worst), MODEL (default: the shipped model,
# `nn`), OUT (default out/robustness), SIMBENCH (the binary; default
# target/release/simbench), GRID (default: the shipped evaluation grid), TRIALS (default:
# the grid's), JOBS (threads; default: what the machine has). One run takes about 35 s
# on 2 cores with the shipped grid.
#SBATCH --job-name=simbench-robustness
#SBATCH --cpus-per-task=2
#SBATCH --time=00:10:00
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
# sbatch runs a spool copy of the script: the checkout is where the job was submitted
if [ ! -f "$root/scripts/lib/array.sh" ] && [ -n "${SLURM_SUBMIT_DIR:-}" ]; then
    root=$SLURM_SUBMIT_DIR
fi
bin=${SIMBENCH:-$root/target/release/simbench}
out=${OUT:-$root/out/robustness}
model=${MODEL:-nn}
read -r -a perturbations <<< "${PERTURBATIONS:-none eraser-friction=0.8 eraser-friction=1.2 eraser-stiffness=0.8 eraser-stiffness=1.2 rotor-inertia=1.5 joint-friction=1.5 eraser-friction=1.2,eraser-stiffness=0.8,rotor-inertia=1.5,joint-friction=1.5}"
jobs=${JOBS:-$(nproc)}
mkdir -p "$out"

one() {
    local k=$1 p=${perturbations[$1]} d="$out/run-$1"
    local args=()
    [ "$p" != "none" ] && args=(--perturb "$p")
    "$bin" sweep --methods "$model,motion-copy" --out "$d" --jobs "$jobs" --force \
        ${GRID:+--grid "$GRID"} ${TRIALS:+--trials "$TRIALS"} "${args[@]}" > /dev/null
    echo "$p" > "$d/perturbation.txt"
    echo "$p: $d/summary.json"
}

report() {
    local args=()
    for k in "${!perturbations[@]}"; do
        # the perturbation the run was made with, as it wrote it
        local label
        label=$(cat "$out/run-$k/perturbation.txt" 2>/dev/null || echo "${perturbations[$k]}")
        args+=("$label" "$out/run-$k/summary.json")
    done
    python3 "$root/scripts/sweep_table.py" --label perturbation --noun runs "${args[@]}"
}

# shellcheck source=scripts/lib/array.sh
. "$root/scripts/lib/array.sh"
array_main scripts/robustness.sh "${#perturbations[@]}" "perturbation in PERTURBATIONS" one report "${1:-}"
