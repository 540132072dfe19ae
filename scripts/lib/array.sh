# Sourced by the study scripts: one task per index, on one machine or as a SLURM array.
#
#   array_main USAGE COUNT WHAT ONE REPORT [ARG]
#
# With ARG `report`: runs REPORT. As a SLURM array task (SLURM_ARRAY_TASK_ID = k): runs
# `ONE k`, refusing a k beyond COUNT − 1 (WHAT names what the tasks are, for that
# message). Otherwise: `ONE k` for every k in order, then REPORT.
array_main() {
    local usage=$1 count=$2 what=$3 one=$4 report=$5
    case "${6:-}" in
        report) "$report"; exit 0 ;;
        "") ;;
        *) echo "usage: $usage [report]" >&2; exit 2 ;;
    esac
    if [ -n "${SLURM_ARRAY_TASK_ID:-}" ]; then
        local k=$SLURM_ARRAY_TASK_ID
        if [ "$k" -ge "$count" ]; then
            echo "SLURM_ARRAY_TASK_ID=$k: expected 0–$((count - 1)), one per $what" >&2
            exit 2
        fi
        "$one" "$k"
    else
        local k
        for ((k = 0; k < count; k++)); do "$one" "$k"; done
        "$report"
    fi
}
