#!/usr/bin/env bash
# The crack-pressure spectra of the dynamic FEM cases against the paper's
# peaks (§4: about 2, 12 and 18 kHz for the mechanical loading; a single
# dominant peak for the hydraulic one): the table of docs/results.md,
# "Figs. 15–17" (issue 22 item 6). Each run writes spectrum.csv (Hann
# window, least-squares line removed, no zero-padding: the bin width is the
# resolution Δf = 1/T of the record T). Per run: the largest bin, and the
# peaks from 1 kHz up, the largest local maxima that dominate ±1 kHz (at
# least ±2 bins), their frequency refined by a parabola through ln A at the
# three bins.
#   bash benches/fem-dynamic-spectra.sh      (≈ 3 min of CPU)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
exe=target/release/rupture
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
run() { local dir=$1; shift; "$exe" run "$@" --set "cohesive.stations=[]" --out "$out/$dir" --quiet > /dev/null; }
run mech fem_dynamic_mechanical
run mech_12ms fem_dynamic_mechanical --set drive.end_time=12e-3
run mech_h0.01 fem_dynamic_mechanical --set cohesive.mesh.x.fine_size=0.01 --set cohesive.mesh.y.fine_size=0.01 --set drive.dt=2.5e-6
run hydr fem_dynamic_hydraulic
run hydr_h0.01 fem_dynamic_hydraulic --set cohesive.mesh.x.fine_size=0.01 --set cohesive.mesh.y.fine_size=0.01 --set drive.dt=2.5e-6
python3 - "$out" <<'PY'
import csv, math, os, sys
d = sys.argv[1]
cases = [
    ("mech", "`fem_dynamic_mechanical` (built-in: h = 0.02 m, Δt = 5 µs, 6 ms)", "mouth"),
    ("mech_12ms", "the same, 12 ms", "mouth"),
    ("mech_h0.01", "the same, h = 0.01 m, Δt = 2.5 µs", "mouth"),
    ("hydr", "`fem_dynamic_hydraulic` (built-in: h = 0.02 m, Δt = 5 µs)", "notch-tip crack"),
    ("hydr_h0.01", "the same, h = 0.01 m, Δt = 2.5 µs (crack speed 0.97 c_R)", "notch-tip crack"),
]
print("| run | signal | record T (ms) | Δf = 1/T (Hz) | advances | largest bin: f (kHz), A (kPa) | peaks ≥ 1 kHz: f (kHz), A (kPa), largest first | paper |")
print("|---|---|---|---|---|---|---|---|")
for key, label, signal in cases:
    rows = [(float(r["frequency"]), float(r["amplitude"])) for r in csv.DictReader(open(os.path.join(d, key, "spectrum.csv")))]
    f = [r[0] for r in rows]; a = [r[1] for r in rows]
    df = f[1] - f[0]
    w = max(2, round(1000.0 / df))                 # a peak dominates ±1 kHz (at least ±2 bins)
    top = max(range(1, len(a)), key=lambda k: a[k])
    peaks = []
    for k in range(1, len(a) - 1):
        lo, hi = max(1, k - w), min(len(a), k + w + 1)
        if f[k] >= 1000.0 and a[k] > 0 and a[k] == max(a[lo:hi]) and a[k - 1] > 0 and a[k + 1] > 0:
            la, lb, lc = math.log(a[k - 1]), math.log(a[k]), math.log(a[k + 1])
            den = la - 2 * lb + lc
            delta = 0.5 * (la - lc) / den if den != 0 else 0.0
            peaks.append((a[k], (k + max(-0.5, min(0.5, delta))) * df))
    peaks.sort(reverse=True)
    text = ", ".join(f"{fr / 1e3:.2f} ({amp / 1e3:.3g})" for amp, fr in peaks[:5])
    ticks = list(csv.DictReader(open(os.path.join(d, key, "tip.csv"))))
    adv = sum(1 for r in ticks if int(r["advance"]) > 0)
    paper = "≈ 2, 12, 18 kHz" if key.startswith("mech") else "one dominant peak"
    print(f"| {label} | {signal} pressure | {1e3 / df:.3f} | {df:.0f} | {adv} | {f[top] / 1e3:.2f} ({a[top] / 1e3:.3g}) | {text} | {paper} |")
PY
