#!/usr/bin/env bash
# CI: a real single-node Slurm cluster, and the end-to-end test of scripts/slurm/.
# Called by scripts/test with CI=true, in the background once the test build made
# target/release/qzs (or the binary named by $QZS).
#
#   bash .ci/slurm.sh
#
# Installs the Debian packages slurmctld slurmd slurm-client munge (and pyarrow for
# the table comparison) when missing, starts the cluster in a fresh temporary folder,
# runs tests/slurm/test_slurm.sh, and stops the daemons by their PIDs on every exit,
# also when the test fails. Any failure to install or start Slurm fails the run.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$repo"
export CI=${CI:-true}
t0=$SECONDS
say() { printf '[ci/slurm %3ds] %s\n' "$((SECONDS - t0))" "$*"; }

qzs=${QZS:-$repo/target/release/qzs}
[[ -x $qzs ]] || { say "FAIL: $qzs missing; build it first (cargo build --release -p qzs-cli)"; exit 1; }

as_root=()
if [[ $(id -u) -ne 0 ]]; then
    command -v sudo >/dev/null || { say "FAIL: needs root or sudo to install and run Slurm (SlurmUser=root)"; exit 1; }
    as_root=(sudo -E)
fi

if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null ||
    ! command -v sbatch >/dev/null || ! command -v munged >/dev/null; then
    say "installing slurmctld slurmd slurm-client munge"
    "${as_root[@]}" apt-get update -qq
    "${as_root[@]}" env DEBIAN_FRONTEND=noninteractive \
        apt-get install -y -qq --no-install-recommends slurmctld slurmd slurm-client munge >/dev/null
fi
if ! python3 -c 'import pyarrow' 2>/dev/null; then
    say "installing pyarrow"
    python3 -m pip install --quiet pyarrow 2>/dev/null ||
        python3 -m pip install --quiet --break-system-packages pyarrow
fi

state=$(mktemp -d "${TMPDIR:-/tmp}/qzs-ci-slurm.XXXXXX")
stop_cluster() {
    local rc=$?
    "${as_root[@]}" "$repo/scripts/slurm/local-cluster.sh" stop "$state" || rc=1
    if ((rc == 0)); then
        rm -rf "$state"
    else
        say "cluster files kept in $state"
    fi
    say "done (exit $rc)"
    exit "$rc"
}
trap stop_cluster EXIT
# A signal must reach stop_cluster as a failure (bash would run the EXIT trap with $? = 0).
trap 'exit 130' INT
trap 'exit 143' TERM

"${as_root[@]}" "$repo/scripts/slurm/local-cluster.sh" start "$state"
export SLURM_CONF=$state/slurm.conf
say "cluster up; running tests/slurm/test_slurm.sh"
"${as_root[@]}" env SLURM_CONF="$SLURM_CONF" CI="$CI" bash "$repo/tests/slurm/test_slurm.sh" "$qzs"
