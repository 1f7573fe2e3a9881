#!/bin/sh
# Regenerates the README's pictures (docs/img/*.png) with the documented
# commands (docs/commands.md, "qzs plot"). Run from the repository root:
#   scripts/make-readme-plots.sh
set -eu
cargo build --release -p qzs-cli
qzs=target/release/qzs
out=${TMPDIR:-/tmp}/qzs-readme-plots
rm -rf "$out"
mkdir -p "$out" docs/img

# response and heatmap: a small sweep (scripts/readme-plots.toml).
$qzs sweep scripts/readme-plots.toml --out "$out/sweep"
$qzs plot response "$out/sweep/runs.parquet" \
    --where theta0_deg=40,beta_s=0.7 --where theta0_deg=40,beta_s=0.85 --where theta0_deg=40,beta_s=1 \
    --out docs/img/response.png
$qzs plot heatmap "$out/sweep/designs.parquet" --x theta0_deg --y beta_s \
    --out docs/img/heatmap.png

# frequencies: the study's Fig. 6 (θ0 = 30°, k_v = k_v*).
$qzs plot frequencies --set support.theta0_deg=30 --k-h 100000:2000000:191 \
    --out docs/img/frequencies.png

# history: one crossing at f_p = 2.5 Hz (the study's Figs. 9-12).
$qzs simulate --set pedestrian.fp_hz=2.5 --out "$out/th.parquet"
$qzs plot history "$out/th.parquet" --height 700 --out docs/img/history.png
