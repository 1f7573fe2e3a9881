#!/usr/bin/env bash
# One shard of a qzs sweep per element of a Slurm job array.
#
#   sbatch --array=0-$((N-1)) scripts/slurm/sweep.sbatch N JOB DIR [qzs sweep options...]
#
# N is the number of shards (the size of the whole array, indices 0..N-1):
# element i computes shard i+1 of N. Use scripts/slurm/submit rather than
# calling sbatch by hand: it also submits the dependent reduce step.
#
# A requeued element (--requeue: node failure, pre-emption, `scontrol requeue`)
# runs the same command again and resumes its own shard: committed chunks are
# kept, only the chunks in flight are recomputed. To redo elements that failed
# or were cancelled, submit only their indices with the same N
# (`submit --indices 2 JOB DIR N`). When the last shard finishes, the sweep
# itself writes DIR/runs.parquet and DIR/designs.parquet.
#
# Environment: QZS, the qzs binary (default: qzs on PATH); QZS_WAIT_LOCK_S, how long a
# requeued element waits for its shard's lock (default 600).
#SBATCH --job-name=qzs-sweep
#SBATCH --cpus-per-task=4
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=slurm-%x-%A_%a.out
set -euo pipefail

if [[ $# -lt 3 ]]; then
    echo "usage: sbatch --array=0-<N-1> sweep.sbatch N JOB DIR [qzs sweep options...]" >&2
    exit 2
fi
n_shards=$1
job=$2
dir=$3
shift 3
qzs=${QZS:-qzs}

if ! [[ $n_shards =~ ^[1-9][0-9]*$ ]]; then
    echo "sweep.sbatch: N=$n_shards must be a positive integer (the number of shards)" >&2
    exit 2
fi
if [[ -z ${SLURM_ARRAY_TASK_ID:-} ]]; then
    echo "sweep.sbatch: not a job array element; submit with sbatch --array=0-$((n_shards - 1))" >&2
    exit 2
fi
task=$SLURM_ARRAY_TASK_ID
if ((task >= n_shards)); then
    echo "sweep.sbatch: array index $task is outside 0..$((n_shards - 1)) for N=$n_shards shards" >&2
    exit 2
fi

# Element i is shard i+1 of N, named explicitly: whether the whole array or only some
# indices were submitted (a resubmission, whose _COUNT and _MIN describe only those), and
# whatever index the array starts at (a 1-based --array=1-N ends at the check above).
shard="$((task + 1))/$n_shards"

wait_lock=()
if ((${SLURM_RESTART_COUNT:-0} > 0)); then
    # A requeued element: after a node failure its predecessor's lock can outlive the
    # node for a while (or the old process still runs on a node that stopped answering).
    # Wait for it rather than fail the element, which Slurm would not requeue again.
    wait_lock=(--wait-lock "${QZS_WAIT_LOCK_S:-600}")
fi

echo "sweep.sbatch: job ${SLURM_ARRAY_JOB_ID:-?}_${task} (restart ${SLURM_RESTART_COUNT:-0}) on $(hostname -s):" \
    "$qzs sweep $job --out $dir --shard $shard --threads ${SLURM_CPUS_PER_TASK:-1} ${wait_lock[*]} $*" >&2
# exec: Slurm's signals (scancel, pre-emption, time limit) reach qzs directly.
exec "$qzs" sweep "$job" --out "$dir" --shard "$shard" --threads "${SLURM_CPUS_PER_TASK:-1}" \
    "${wait_lock[@]}" "$@"
