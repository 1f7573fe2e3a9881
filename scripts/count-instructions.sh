#!/usr/bin/env bash
# Instructions per run of the lockstep kernel on the default design (51 pacing
# frequencies, per-design setup included), counted by callgrind: steadier than wall time
# on a shared machine for comparing kernel changes. The count of 1 batch is taken from
# that of 3, so start-up and the first setup cancel.
#
#   scripts/count-instructions.sh [STEPS_PER_PERIOD ...]    (default: 16 5)
#
# Needs valgrind (apt-get install valgrind). Prints the results' checksum too: a change
# meant to keep the bits must keep it.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
command -v valgrind >/dev/null || { echo "count-instructions: valgrind is not installed" >&2; exit 2; }
cargo build --release -q -p qzs-solver --example batch
bin=${CARGO_TARGET_DIR:-target}/release/examples/batch
count() { # repeats steps -> instructions
    valgrind --tool=callgrind --callgrind-out-file=/dev/null "$bin" "$1" "$2" 2>&1 |
        awk '/Collected/ {print $4}'
}
[ $# -gt 0 ] || set -- 16 5
for steps in "$@"; do
    one=$(count 1 "$steps")
    three=$(count 3 "$steps")
    awk -v s="$steps" -v a="$one" -v b="$three" -v sum="$("$bin" 1 "$steps")" \
        'BEGIN { printf "%2d steps per period: %.3f M instructions per run (checksum %s)\n", s, (b - a) / 102 / 1e6, sum }'
done
