#!/usr/bin/env bash
# The crack speed of `fem_dynamic_hydraulic` under refinement of the time
# step and the element size: the table of docs/results.md, "Figs. 15–17"
# (issue 22 item 6). The speed is the mean over the crack's run from
# ℓ = 0.3 m to 1.5 m, from each step's last row of tip.csv.
#   bash benches/fem-dynamic-speed.sh [--with-h0.005]   (≈ 10 min; 0.005 m adds ≈ 30 min)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
exe=target/release/rupture
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
grid=("0.02 5e-6" "0.02 2.5e-6" "0.02 1.25e-6" "0.02 6.25e-7"
      "0.01 5e-6" "0.01 2.5e-6" "0.01 1.25e-6" "0.01 6.25e-7")
[ "${1:-}" = "--with-h0.005" ] && grid+=("0.005 2.5e-6")
for g in "${grid[@]}"; do
    set -- $g
    "$exe" run fem_dynamic_hydraulic --set "drive.dt=$2" \
        --set "cohesive.mesh.x.fine_size=$1" --set "cohesive.mesh.y.fine_size=$1" \
        --out "$out/h$1_dt$2" --quiet > /dev/null
done
python3 - "$out" <<'PY'
import csv, collections, glob, json, math, os, sys
G, rho, nu = 6e9, 2400.0, 0.2                      # the scenario's material
cs = math.sqrt(G / rho)
cr = cs * (0.862 + 1.14 * nu) / (1 + nu)           # Rayleigh speed (Viktorov's fit)
print(f"c_s = {cs:.0f} m/s, c_R = {cr:.0f} m/s")
print()
print("| h (m) | Δt (µs) | h/Δt (m/s) | t at ℓ = 0.3 m (ms) | t at ℓ = 1.5 m (ms) | mean speed (m/s) | speed / c_R | steps with 0 / 1 / 2 / ≥3 advances |")
print("|---|---|---|---|---|---|---|---|")
runs = []
for d in glob.glob(os.path.join(sys.argv[1], "h*_dt*")):
    name = os.path.basename(d)
    h = float(name.split("_")[0][1:]); dt = float(name.split("dt")[1])
    if not os.path.exists(os.path.join(d, "summary.json")):
        continue                                   # a run that did not finish
    rows = list(csv.DictReader(open(os.path.join(d, "tip.csv"))))
    last, adv = {}, collections.Counter()
    for r in rows:
        last[int(r["step"])] = r
        if int(r["advance"]) > 0:
            adv[int(r["step"])] += 1
    steps = sorted(last)
    tl = [(float(last[s]["time"]), float(last[s]["crack_length"]), adv[s]) for s in steps]
    at = lambda x: next((t for t, l, _ in tl if l >= x), None)
    t3, t15 = at(0.3), at(1.5)
    count = collections.Counter(min(a, 3) for t, l, a in tl if 0.3 <= l <= 1.5)
    v = 1.2 / (t15 - t3) if t3 is not None and t15 is not None else float("nan")
    runs.append((-h, -dt, f"| {h:g} | {dt * 1e6:g} | {h / dt:.0f} | {t3 * 1e3:.4f} | {t15 * 1e3:.4f} | {v:.0f} | {v / cr:.2f} | "
                 + " / ".join(str(count[k]) for k in range(4)) + " |"))
for *_, line in sorted(runs):
    print(line)
PY
