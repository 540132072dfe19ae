#!/usr/bin/env bash
# The default pipeline over several training seeds: for each seed, `train --seed S` on
# the default demonstrations, `select --ensemble 5`, and the evaluation sweep of that
# ensemble against motion copying; then one table of every seed's rates, their mean and
# the worst. Each seed is independent, so the same script runs
#
#   on one machine:      scripts/study.sh                  (seeds one after another)
#   as a SLURM array:    sbatch --array=0-4 scripts/study.sh   (from the checkout; one seed per array task;
#                        SLURM_ARRAY_TASK_ID picks the seed from SEEDS), then, once every
#                        task has finished: scripts/study.sh report
#
# Settings (environment): SEEDS (default "0 1 2 3 4": the seed of array task k is the
# k-th), OUT (default out/study), SIMBENCH (the binary; default target/release/simbench),
# EPOCHS (default 1500), CHECKPOINT_EVERY (default 50), ENSEMBLE (snapshots in the
# ensemble; default 5), SWEEP_TRIALS (default: the
# grid's 3), SELECT_GRID and SWEEP_GRID (default: the shipped grids), JOBS (threads per
# task; default: what the machine has), TRAIN_ARGS (more `simbench train` options, e.g.
# "--target residual" for the output relative to the slave's; default none). The
# demonstrations are collected once, by the first task that finds them missing (a lock
# makes concurrent tasks wait), in OUT/demos.
# One seed's run takes about 25 minutes on 2 cores (more beside other work).
#SBATCH --job-name=simbench-study
#SBATCH --cpus-per-task=2
#SBATCH --time=01:00:00
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
# sbatch runs a spool copy of the script: the checkout is where the job was submitted
if [ ! -f "$root/scripts/lib/array.sh" ] && [ -n "${SLURM_SUBMIT_DIR:-}" ]; then
    root=$SLURM_SUBMIT_DIR
fi
bin=${SIMBENCH:-$root/target/release/simbench}
out=${OUT:-$root/out/study}
read -r -a seeds <<< "${SEEDS:-0 1 2 3 4}"
epochs=${EPOCHS:-1500}
every=${CHECKPOINT_EVERY:-50}
ensemble=${ENSEMBLE:-5}
jobs=${JOBS:-$(nproc)}
mkdir -p "$out"

demos() {
    # one collection for every task: the first takes the lock and collects
    (
        flock 9
        if [ ! -f "$out/demos/manifest.json" ]; then
            "$bin" collect --out "$out/demos" --force > /dev/null
        fi
    ) 9> "$out/.demos.lock"
}

one_seed() {
    local s=$1 d="$out/seed-$1"
    demos
    "$bin" train --data "$out/demos" --out "$d/model" --seed "$s" --epochs "$epochs" \
        --checkpoint-every "$every" --force ${TRAIN_ARGS:-} > /dev/null
    "$bin" select --models "$d/model" --out "$d/select" --ensemble "$ensemble" --jobs "$jobs" --force \
        ${SELECT_GRID:+--grid "$SELECT_GRID"} > /dev/null
    "$bin" sweep --methods "$d/select/ensemble,motion-copy" --out "$d/sweep" --jobs "$jobs" \
        --force ${SWEEP_GRID:+--grid "$SWEEP_GRID"} ${SWEEP_TRIALS:+--trials "$SWEEP_TRIALS"} \
        > /dev/null
    echo "seed $s: $d/sweep/summary.json"
}

report() {
    local args=()
    for s in "${seeds[@]}"; do args+=("$s" "$out/seed-$s/sweep/summary.json"); done
    python3 "$root/scripts/sweep_table.py" --label seed --noun seeds "${args[@]}"
}

one_task() { one_seed "${seeds[$1]}"; }

# shellcheck source=scripts/lib/array.sh
. "$root/scripts/lib/array.sh"
array_main scripts/study.sh "${#seeds[@]}" "seed in SEEDS" one_task report "${1:-}"
