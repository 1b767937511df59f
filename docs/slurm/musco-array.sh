#!/bin/bash
# A musco batch as a Slurm job array: N tasks each solve one part (--shard K/N) of the
# problems in PROBLEMS into one output directory, then a dependent job merges the tasks'
# summaries into the summary an unsharded run writes (docs/cluster.md).
#
#   sbatch --array=1-8 docs/slurm/musco-array.sh problems/ results/
#
# Re-submitting the same command after a task hit its time limit (or was cancelled) solves
# only what is missing: --resume skips every problem whose outputs are complete.
#
# The task count is taken from the array itself (SLURM_ARRAY_TASK_COUNT), so it is given once,
# in --array. K counts from 1: submit --array=1-N (a 0-based array is refused by musco).
# For `musco fit`, replace the solve line by
#   musco fit "$PROBLEMS" --shard "$K/$N" --resume --summary "$SUMMARIES/shard-$K.csv" \
#       --plot "$OUT/plots"
#
#SBATCH --job-name=musco
#SBATCH --cpus-per-task=4
#SBATCH --time=01:00:00
#SBATCH --output=musco-%A_%a.log

set -euo pipefail

PROBLEMS=${1:?usage: sbatch --array=1-N musco-array.sh PROBLEMS_DIR OUT_DIR}
OUT=${2:?usage: sbatch --array=1-N musco-array.sh PROBLEMS_DIR OUT_DIR}
MUSCO=${MUSCO:-musco}
SUMMARIES="$OUT/summaries"

if [[ -z "${SLURM_ARRAY_TASK_ID:-}" ]]; then
    echo "submit as an array: sbatch --array=1-N $0 PROBLEMS_DIR OUT_DIR" >&2
    exit 1
fi
K=$SLURM_ARRAY_TASK_ID
N=$SLURM_ARRAY_TASK_COUNT

# musco's batch threads: the task's cores.
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}

# Exit 2 (a problem ran but was not solved, e.g. infeasible) is a result, not a failure of the
# task: its summary row says which. Anything else (1: bad input, 143: time limit) fails it.
status=0
"$MUSCO" solve "$PROBLEMS" --out "$OUT" --shard "$K/$N" --resume \
    --summary "$SUMMARIES/shard-$K.csv" || status=$?
if [[ $status -ne 0 && $status -ne 2 ]]; then
    exit "$status"
fi

# The first task submits the merge, to run once every task of the array has ended well. It
# names the N summaries (a missing one is an error naming it), not the directory, so that
# summaries of an earlier submission with another N are not mixed in.
if [[ $K -eq ${SLURM_ARRAY_TASK_MIN:-1} ]]; then
    shards=$(for k in $(seq 1 "$N"); do printf "'%s' " "$SUMMARIES/shard-$k.csv"; done)
    sbatch --dependency="afterok:$SLURM_ARRAY_JOB_ID" --job-name=musco-merge \
        --output="musco-merge-%j.log" \
        --wrap "'$MUSCO' merge-summaries $shards --summary '$OUT/summary.csv'"
fi
