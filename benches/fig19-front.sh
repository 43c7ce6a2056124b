#!/usr/bin/env bash
# The turns of the debonding front's speed (paper Fig. 19: fast growth and
# slow-down) for the three brittle thresholds, and for the low one under
# refinement of the mesh and the time step: the table of docs/results.md,
# "Fig. 19". Each row is one run's front_speed.csv (windows of T_f/12).
#   bash benches/fig19-front.sh > /tmp/fig19.md
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
exe=target/release/rupture
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
echo "| scenario | elements | Δt (µs) | turns: fast (+) / slow (−) at t (ms): speed (m/s) |"
echo "|---|---|---|---|"
row() {
    local name=$1 elements=$2 dt=$3
    local dir="$out/$name-$elements-$dt"
    "$exe" run "$name" --set "beam.elements=$elements" --set "time.dt=$dt" \
        --out "$dir" --quiet > /dev/null
    local turns
    turns=$(awk -F, 'NR > 1 && $3 != "" {
        printf "%s%s %.2f: %.1f", sep, ($3 == "fast" ? "+" : "−"), $1 * 1e3, $2; sep = ", "
    }' "$dir/front_speed.csv")
    echo "| $name | $elements | $(awk "BEGIN { print $dt * 1e6 }") | $turns |"
}
for name in beam_fig19_low beam_fig19_mid beam_fig19_high; do
    row "$name" 400 1e-5
done
for elements in 800 1600; do
    for dt in 1e-5 2.5e-6; do
        row beam_fig19_low "$elements" "$dt"
    done
done
row beam_fig19_low 400 2.5e-6
