#!/usr/bin/env bash
# The reduce step of a qzs sweep on Slurm: runs after the sweep array
# (scripts/slurm/submit gives it --dependency=afterok:ARRAY,singleton) and
# checks that every shard is complete, then makes sure DIR/runs.parquet and
# DIR/designs.parquet are written. The last shard to finish normally writes
# them already; this step is the safety net that also verifies completeness.
#
#   sbatch scripts/slurm/reduce.sbatch DIR
#
# Fails (exit 3) and names the incomplete shards when chunks are missing:
# resubmit them with `scripts/slurm/submit --indices K JOB DIR N`.
#
# Environment: QZS, the qzs binary (default: qzs on PATH).
#SBATCH --job-name=qzs-reduce
#SBATCH --cpus-per-task=1
#SBATCH --open-mode=append
#SBATCH --output=slurm-%x-%j.out
set -euo pipefail

if [[ $# -ne 1 ]]; then
    echo "usage: sbatch reduce.sbatch DIR" >&2
    exit 2
fi
dir=$1
qzs=${QZS:-qzs}

"$qzs" status "$dir" || true
rc=0
"$qzs" reduce "$dir" || rc=$?
if ((rc == 3)); then
    echo "reduce.sbatch: $dir is incomplete (see the shards above); resubmit the missing array indices with" \
        "scripts/slurm/submit --indices K JOB $dir N" >&2
fi
exit "$rc"
