#!/usr/bin/env bash
# End-to-end test of scripts/slurm/ on a real (single-node) Slurm cluster.
#
#   SLURM_CONF=... tests/slurm/test_slurm.sh [QZS_BINARY]
#
# Needs a running cluster (scripts/slurm/local-cluster.sh start; .ci/slurm.sh does it all),
# the qzs binary (default: target/release/qzs of this repository) and python3 with pyarrow.
#
# 1. a single-process reference run of tests/slurm/job.toml;
# 2. `submit` of the same job as a 4-task array (1 CPU each) with the dependent reduce;
# 3. element 1 is cancelled once it has committed a chunk, and only index 1 is resubmitted
#    (`submit --indices 1`, with its own reduce); the first reduce must never run;
# 4. element 2 is requeued mid-way (as on pre-emption) and must resume its own shard;
# 5. every job must end as expected, every chunk be computed exactly once, and
#    runs.parquet / designs.parquet equal those of the reference row for row.
#
# Without Slurm it skips (exit 0) unless CI=true, where it fails.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
submit=$repo/scripts/slurm/submit
job=$repo/tests/slurm/job.toml
qzs=${1:-${QZS:-$repo/target/release/qzs}}
# Options of `qzs sweep` for both runs: small chunks so that each shard has several.
sweep_opts=(--chunk-runs 240)
tasks=4
timeout_s=${QZS_SLURM_TEST_TIMEOUT_S:-300}

say() { printf '[test_slurm %3ds] %s\n' "$SECONDS" "$*"; }
fail() {
    say "FAIL: $*" >&2
    exit 1
}
skip_or_fail() {
    if [[ ${CI:-} == true ]]; then
        fail "$* (CI=true: Slurm must be available)"
    fi
    say "SKIP: $*"
    exit 0
}

command -v sbatch >/dev/null || skip_or_fail "sbatch not found (apt-get install slurm-client, or run .ci/slurm.sh)"
sinfo -h -o %t >/dev/null 2>&1 || skip_or_fail "no Slurm cluster answers (SLURM_CONF=${SLURM_CONF:-unset}); start one with scripts/slurm/local-cluster.sh start"
[[ $qzs == /* ]] || qzs=$(cd "$(dirname "$qzs")" && pwd)/$(basename "$qzs")
[[ -x $qzs ]] || fail "qzs binary $qzs not found; cargo build --release -p qzs-cli"
python3 -c 'import pyarrow' 2>/dev/null || fail "python3 with pyarrow is needed (pip install pyarrow)"

tmp=$(mktemp -d "${TMPDIR:-/tmp}/qzs-slurm-test.XXXXXX")
ref=$tmp/ref
out=$tmp/slurm
name=""
dump() {
    say "---- diagnostics"
    squeue -a -o '%i %j %T %r' || true
    for f in "$out"/slurm-logs/*.out; do
        [[ -e $f ]] || continue
        echo "---- $f"
        tail -n 30 "$f"
    done
    "$qzs" status "$out" 2>&1 || true
}
cleanup() {
    local rc=$?
    if ((rc != 0)); then
        dump >&2 || true
    fi
    # Never leave our jobs behind (the cluster is stopped after us).
    if [[ -n $name ]]; then
        scancel -n "$name" 2>/dev/null || true
    fi
    if ((rc == 0)) && [[ -z ${QZS_SLURM_TEST_KEEP:-} ]]; then
        rm -rf "$tmp"
    else
        say "files kept in $tmp"
    fi
    exit "$rc"
}
trap cleanup EXIT
# A signal must reach cleanup as a failure (bash would run the EXIT trap with $? = 0).
trap 'exit 130' INT
trap 'exit 143' TERM

# scontrol's field KEY of job ID ("" if unknown).
field() {
    scontrol -o show job "$1" 2>/dev/null | tr ' ' '\n' | sed -n "s/^$2=//p" | head -n 1
}
# Chunks done and total of shard i/N, from `qzs status --json` ("0 0" before the shard started).
shard_chunks() {
    "$qzs" status "$out" --json 2>/dev/null | python3 -c '
import json, sys
want = sys.argv[1]
try:
    s = json.load(sys.stdin)
except ValueError:
    print(0, 0); sys.exit()
for sh in s.get("shards", []):
    if sh["shard"] == want:
        print(sh["chunks_done"], sh["chunks_total"]); break
else:
    print(0, 0)' "$1"
}
# Wait until the command succeeds, at most timeout_s.
wait_for() {
    local what=$1 t0=$SECONDS
    shift
    until "$@"; do
        ((SECONDS - t0 < timeout_s)) || fail "timed out after ${timeout_s} s waiting for: $what"
        sleep 0.2
    done
}
# True when element ID runs and its shard has committed a chunk but is not complete;
# fails the test when the shard completed before we could catch it.
running_midway() {
    local id=$1 shard=$2 n_done total
    [[ $(field "$id" JobState) == RUNNING ]] || return 1
    read -r n_done total < <(shard_chunks "$shard")
    if ((total > 0 && n_done >= total)); then
        fail "shard $shard finished before it could be interrupted; make tests/slurm/job.toml bigger"
    fi
    ((n_done >= 1))
}
state_is() { [[ $(field "$1" JobState) == "$2" ]]; }
gone() { [[ -z $(squeue -h -j "$1" -o %i 2>/dev/null) ]]; }
# An squeue that fails (a slurmctld timeout on a busy machine) is not an empty queue:
# ask again, and fail the test only when it keeps failing.
queue_empty() {
    local out tries=0
    until out=$(squeue -h -n "$name" -o %i); do
        ((++tries < 10)) || fail "squeue keeps failing"
        sleep 2
    done
    [[ -z $out ]]
}

say "qzs: $qzs; cluster: $(sinfo -h -N -o '%N %c CPUs %t')"

# 1. The reference: one process, the whole sweep.
say "reference run (single process)"
"$qzs" sweep "$job" --out "$ref" --threads 2 "${sweep_opts[@]}" 2>"$tmp/ref.log" || {
    cat "$tmp/ref.log" >&2
    fail "reference sweep failed"
}
[[ -f $ref/runs.parquet && -f $ref/designs.parquet ]] || fail "the reference run wrote no final tables"
say "reference done"

# The wrapper refuses bad arguments before submitting anything.
rc=0
"$submit" --qzs "$qzs" --indices "$tasks" "$job" "$tmp/bad" "$tasks" 2>/dev/null || rc=$?
((rc == 2)) || fail "submit --indices $tasks of $tasks tasks: exit $rc, expected 2"
# More CPUs per task than any node has would leave the array pending forever: refused,
# naming what to pass.
node_cpus=$(sinfo -h -N -o '%c' | sort -n | tail -1)
rc=0
msg=$("$submit" --qzs "$qzs" --cpus $((node_cpus + 1)) "$job" "$tmp/bad" "$tasks" 2>&1) || rc=$?
((rc == 2)) || fail "submit --cpus $((node_cpus + 1)) on $node_cpus-CPU nodes: exit $rc, expected 2"
[[ $msg == *"pass --cpus $node_cpus or fewer"* ]] || fail "submit --cpus too many: unexpected message: $msg"
[[ ! -e $tmp/bad ]] || fail "a refused submit created $tmp/bad"
dry=$("$submit" --dry-run --qzs "$qzs" --cpus 1 --mem 1G "$job" "$tmp/dry" "$tasks" -- "${sweep_opts[@]}")
[[ $dry == *"--mem=1G --array="* ]] || fail "submit --dry-run --mem 1G: no --mem in the array command: $dry"
[[ $dry == *"--array=0-$((tasks - 1))"*"--requeue"*"sweep.sbatch $tasks $job"* ]] ||
    fail "submit --dry-run printed an unexpected array command: $dry"
[[ $dry == *"--dependency=afterok:ARRAY_JOB_ID,singleton"*"reduce.sbatch"* ]] ||
    fail "submit --dry-run printed an unexpected reduce command: $dry"

# 2. The array with its dependent reduce. Every committed chunk is traced.
export QZS_TRACE_CHUNKS=$tmp/trace
read -r array reduce < <("$submit" --qzs "$qzs" --cpus 1 "$job" "$out" "$tasks" -- "${sweep_opts[@]}")
[[ $array =~ ^[0-9]+$ && $reduce =~ ^[0-9]+$ ]] || fail "submit printed '$array $reduce', expected two job ids"
name=$(field "$reduce" JobName)
say "array $array, reduce $reduce (job name $name)"
[[ $(field "$reduce" Dependency) == *afterok:${array}_\**singleton* ]] ||
    fail "reduce dependency is '$(field "$reduce" Dependency)', expected afterok on the array and singleton"

# 3. Cancel element 1 mid-way, resubmit only index 1.
wait_for "element ${array}_1 running with a committed chunk" running_midway "${array}_1" 2/$tasks
read -r done_before total < <(shard_chunks 2/$tasks)
say "cancelling ${array}_1 at $done_before/$total chunks of shard 2/$tasks"
scancel "${array}_1"
wait_for "${array}_1 to be cancelled" state_is "${array}_1" CANCELLED
wait_for "${array}_1 to leave the queue" gone "${array}_1"
read -r done_after total < <(shard_chunks 2/$tasks)
((done_after < total)) || fail "shard 2/$tasks is complete although its element was cancelled"
say "shard 2/$tasks left at $done_after/$total chunks; resubmitting index 1"
read -r array2 reduce2 < <("$submit" --qzs "$qzs" --cpus 1 --indices 1 "$job" "$out" "$tasks" -- "${sweep_opts[@]}")
[[ $array2 =~ ^[0-9]+$ && $reduce2 =~ ^[0-9]+$ ]] || fail "resubmit printed '$array2 $reduce2'"
say "resubmitted: array $array2, reduce $reduce2"

# 4. Requeue element 2 mid-way (as a pre-emption would); it must resume shard 3.
wait_for "element ${array}_2 running with a committed chunk" running_midway "${array}_2" 3/$tasks
read -r done_before total < <(shard_chunks 3/$tasks)
say "requeueing ${array}_2 at $done_before/$total chunks of shard 3/$tasks"
scontrol requeue "${array}_2"
# Slurm delays a requeued job by ~2 minutes; let it start as soon as a CPU is free.
wait_for "${array}_2 to be pending again" state_is "${array}_2" PENDING
# Not within the second of the requeue: slurmd revoked the old credential with a
# 1 s resolution and kills a relaunch in that second ("Job credential revoked"),
# which would leave the element FAILED.
sleep 2
scontrol update jobid="${array}_2" StartTime=now

# 5. Everything ends; check each job.
wait_for "all jobs of $name to end" queue_empty
say "queue empty"
expect() {
    local id=$1 state=$2 exit_code=${3:-} got
    got=$(field "$id" JobState)
    [[ $got == "$state" ]] || fail "job $id: state $got, expected $state"
    if [[ -n $exit_code ]]; then
        got=$(field "$id" ExitCode)
        [[ $got == "$exit_code" ]] || fail "job $id: exit code $got, expected $exit_code"
    fi
}
expect "${array}_0" COMPLETED 0:0
expect "${array}_1" CANCELLED
expect "${array}_2" COMPLETED 0:0
expect "${array}_3" COMPLETED 0:0
expect "${array2}_1" COMPLETED 0:0
expect "$reduce2" COMPLETED 0:0
[[ $(field "${array}_2" Restarts) == 1 ]] || fail "${array}_2 was not requeued (Restarts=$(field "${array}_2" Restarts))"
# The first reduce depended on the cancelled element: Slurm must have dropped it unrun.
[[ $(field "$reduce" JobState) == CANCELLED ]] || fail "reduce $reduce: state $(field "$reduce" JobState), expected CANCELLED"
[[ ! -e $out/slurm-logs/reduce-$reduce.out ]] || fail "reduce $reduce ran although an element was cancelled"
grep -q -- "--shard 2/$tasks" "$out/slurm-logs/sweep-${array2}_1.out" ||
    fail "the resubmitted element did not run shard 2/$tasks"
[[ $(grep -c "sweep.sbatch: job ${array}_2 " "$out/slurm-logs/sweep-${array}_2.out") == 2 ]] ||
    fail "the log of ${array}_2 does not show two starts"
grep -q "sweep.sbatch: job ${array}_2 (restart 1).*--shard 3/$tasks .*--wait-lock" "$out/slurm-logs/sweep-${array}_2.out" ||
    fail "the requeued element did not run shard 3/$tasks waiting for its lock"

# Completeness, and every chunk computed exactly once over all processes.
status_json=$("$qzs" status "$out" --json)
read -r complete reduced chunks_total < <(python3 -c '
import json, sys
s = json.loads(sys.argv[1])
print(str(s["complete"]).lower(), str(s["reduced"]).lower(), s["chunks_total"])' "$status_json")
[[ $complete == true && $reduced == true ]] || fail "status after the run: complete=$complete reduced=$reduced"
[[ -s $QZS_TRACE_CHUNKS ]] || fail "no chunk trace written to $QZS_TRACE_CHUNKS"
dups=$(grep '^computed ' "$QZS_TRACE_CHUNKS" | sort | uniq -d)
[[ -z $dups ]] || fail "chunks computed more than once: $dups"
traced=$(grep '^computed ' "$QZS_TRACE_CHUNKS" | sort -u | wc -l)
((traced == chunks_total)) || fail "$traced chunks traced, $chunks_total in the sweep"
say "all $chunks_total chunks computed exactly once"

# The final tables equal the single-process run.
python3 "$repo/tests/slurm/compare_tables.py" "$ref" "$out" || fail "final tables differ from the single-process run"
say "PASS"
