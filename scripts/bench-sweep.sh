#!/usr/bin/env bash
# Sweep throughput and memory, timed from outside (docs/benchmarks.md):
#  1. the mixed grid of docs/benchmarks.md (10 x 10 x 2 designs: theta0 30-50 deg, beta_s 0.8-0.98,
#     lambda 0 | 19811 N s/m, at 51 f_p, default load model and tolerance) with --threads 1:
#     wall-clock runs/s of the whole `qzs sweep` process (target 10000, goal 30000);
#  2. a fixed grid (20000 runs, moving force) with --threads 1 and --threads 2: runs/s of each and
#     the ratio (target >= 1.8x on 2 cores), next to the solver's single-thread throughput (`qzs bench`);
#  3. peak memory of a 10-million-run grid run as a slice (--shard 1/2000), target < 200 MiB;
#  4. with --default-job: the built-in default job (945 438 runs) on all cores, wall time
#     and peak memory (target 60 s, goal 30 s; it takes tens of minutes on 2 cores today).
# Prints the CPU and the instruction set the kernel runs first.
# Usage: scripts/bench-sweep.sh [--default-job] [path/to/qzs]   (default: builds target/release/qzs)
set -euo pipefail
cd "$(dirname "$0")/.."
DEFAULT_JOB=false
if [ "${1:-}" = "--default-job" ]; then DEFAULT_JOB=true; shift; fi
QZS=${1:-}
if [ -z "$QZS" ]; then
  cargo build --release -q -p qzs-cli
  QZS=target/release/qzs
fi
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT

wall() { python3 -c "import sys; print('%.2f' % (float(sys.argv[2]) - float(sys.argv[1])))" "$1" "$2"; }
echo "CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //'); $(nproc) cores; $(grep -q avx512f /proc/cpuinfo && echo 'AVX-512' || echo 'AVX2 only, no AVX-512')"
"$QZS" bench --json --repeat 1 --no-grid --skip-reference 2>/dev/null | python3 -c "import json,sys; print('kernel instruction set:', json.load(sys.stdin)['isa'])" || true

cat > "$TMP/mixed.toml" <<'TOML'
[grid]
"support.theta0_deg" = { from = 30.0, to = 50.0, count = 10 }
"support.beta_s" = { from = 0.8, to = 0.98, count = 10 }
"support.lambda_n_s_per_m" = [0.0, 19811.0]
"pedestrian.fp_hz" = { from = 1.5, to = 3.0, count = 51 }
TOML
start=$(date +%s.%N)
"$QZS" sweep "$TMP/mixed.toml" --out "$TMP/mixed" --threads 1 --progress quiet
end=$(date +%s.%N)
secs=$(wall "$start" "$end")
printf 'mixed grid, --threads 1: 10200 runs in %s s wall = %.0f runs/s (target 10000, goal 30000)\n' "$secs" "$(python3 -c "print(10200 / $secs)")"

# force_job FILE THETA0_FROM THETA0_TO THETA0_COUNT BETA_S_COUNT [AXIS]: writes a job of the moving
# force over theta0 (deg), beta_s 0.7-1.0, the grid line AXIS if given, and 50 f_p 1.5-3.0 Hz.
force_job() {
  cat > "$1" <<TOML
[pedestrian]
load_model = "force"
[grid]
"support.theta0_deg" = { from = $2, to = $3, count = $4 }
"support.beta_s" = { from = 0.7, to = 1.0, count = $5 }
${6:+$6
}"pedestrian.fp_hz" = { from = 1.5, to = 3.0, count = 50 }
TOML
}
force_job "$TMP/fixed.toml" 30.0 50.0 20 20

rate() { # runs/s of the compute phase, from the finished progress file
  python3 -c "import json,sys; print('%.1f' % json.load(open(sys.argv[1]))['runs_per_s'])" "$1/progress-shard-1-of-1.json"
}

declare -A R
for t in 1 2; do
  start=$(date +%s.%N)
  "$QZS" sweep "$TMP/fixed.toml" --out "$TMP/t$t" --threads "$t" --progress quiet 2>/dev/null
  end=$(date +%s.%N)
  R[$t]=$(rate "$TMP/t$t")
  printf 'sweep --threads %s: %8s runs/s (compute), %.2f s wall for 20000 runs\n' "$t" "${R[$t]}" "$(echo "$end - $start" | bc -l)"
done
cmp -s "$TMP/t1/runs.parquet" "$TMP/t2/runs.parquet" && echo "tables identical for --threads 1 and 2" || echo "WARNING: tables differ"
printf 'speed-up 2 threads / 1 thread: %.2fx (target >= 1.8x on 2 idle cores)\n' "$(echo "${R[2]} / ${R[1]}" | bc -l)"
if solver=$("$QZS" bench --json 2>/dev/null | python3 -c "import json,sys; print('%.1f' % json.load(sys.stdin)['runs_per_s_per_core'])" 2>/dev/null); then
  echo "solver alone (qzs bench, default design, load model of the bench): $solver runs/s per core"
fi

# 10 million runs: 100 x 100 x 20 designs x 50 f_p; a 1/2000 slice computes 20 chunks.
force_job "$TMP/big.toml" 10.0 60.0 100 100 '"support.lambda_n_s_per_m" = { from = 0.0, to = 50000.0, count = 20 }'
echo "10-million-run grid, slice --shard 1/2000:"
if [ -x /usr/bin/time ]; then
  /usr/bin/time -v "$QZS" sweep "$TMP/big.toml" --out "$TMP/big" --shard 1/2000 --progress lines --report-memory 2> "$TMP/time.txt" || { cat "$TMP/time.txt"; exit 1; }
  grep -E "^(sweep|estimate|peak memory)" "$TMP/time.txt" || true
  grep "Maximum resident set size" "$TMP/time.txt" | awk '{printf "max RSS (/usr/bin/time): %.1f MiB (target < 200 MiB)\n", $NF/1024}'
else
  "$QZS" sweep "$TMP/big.toml" --out "$TMP/big" --shard 1/2000 --progress lines --report-memory 2>&1 | grep -E "^(sweep|estimate|peak memory)"
  echo "(target < 200 MiB; install the 'time' package for /usr/bin/time -v)"
fi
echo "slice throughput: $(python3 -c "import json,sys; print('%.1f' % json.load(open(sys.argv[1]))['runs_per_s'])" "$TMP/big/progress-shard-1-of-2000.json") runs/s"

if $DEFAULT_JOB; then
  echo "the default job (945438 runs) on $(nproc) cores:"
  start=$(date +%s.%N)
  "$QZS" sweep --out "$TMP/default" --progress lines --progress-interval-s 60 --report-memory 2>&1 | grep -E "^(sweep|estimate|peak memory)"
  end=$(date +%s.%N)
  echo "default job: $(wall "$start" "$end") s wall (target 60 s, goal 30 s)"
fi
