#!/usr/bin/env bash
# The pressure jumps of paper Fig. 5: `kgd_fig5` (the extrinsic insertion)
# with f_t = 1, 3, 5 MPa (G_F = 20 J/m², so K_IC and K_m stay those of
# kgd_cohesive) and segments Δs = 0.2 m (the built-in) and 0.1 m, plus the
# built-in with the default (intrinsic) rule: the table of
# docs/validation-kgd.md, "Fig. 5". From tip.csv: the mouth and notch-tip
# pressure before and after each advance's re-solve, the fraction of steps
# with 0, 1, ≥ 2 advances, the drop against the fixed-volume Griffith
# estimate Δp/p = −2Δℓ/ℓ, the drop over each advance cycle (to the lowest
# pressure before the next advance, against the mean decay t^−1/3), and the
# mean mouth pressure against the M-vertex and (K3) over 4–16 s.
#   bash benches/kgd-fig5-jumps.sh      (≈ 7 min of CPU)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
exe=target/release/rupture
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for ds in 0.2 0.1; do
    for ft in 1e6 3e6 5e6; do
        "$exe" run kgd_fig5 --set "cohesive.law={law=\"linear\",tensile_strength=$ft,fracture_energy=20.0}" \
            --set "cohesive.mesh.x.fine_size=$ds" --set "cohesive.mesh.y.fine_size=$(python3 -c "print($ds/2)")" \
            --set "cohesive.stations=[]" --out "$out/ds${ds}_ft${ft}_extrinsic" --quiet > /dev/null
    done
done
"$exe" run kgd_fig5 --set cohesive.insertion=intrinsic --set "cohesive.stations=[]" \
    --out "$out/ds0.2_ft3e6_intrinsic" --quiet > /dev/null
python3 - "$out" <<'PY'
import collections, csv, glob, math, os, sys, tomllib
print("| Δs (m) | f_t (MPa) | l_ch/Δs | insertion | steps 0 / 1 / ≥ 2 advances | advances at t ≥ 4 s: drops | mouth Δp (kPa) | mouth Δp/p (%) | notch Δp (kPa) | drop / Griffith 2Δℓ/ℓ | Δp/p at the advances near t = 4, 8, 12, 16 s (%) | drop per advance cycle, against t^−1/3 (%) | p_mouth / p_M, mean 4–16 s | p_mouth / p_K3 | ℓ / ℓ_M |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
out = []
for d in sorted(glob.glob(os.path.join(sys.argv[1], "ds*"))):
    name = os.path.basename(d)
    ds = float(name.split("_")[0][2:]); ins = name.split("_")[2]
    sc = tomllib.load(open(os.path.join(d, "scenario.toml"), "rb"))["cohesive"]
    G, mu, Q = sc["shear_modulus"], sc["viscosity"], sc["injection"]
    ft, gf = sc["law"]["tensile_strength"], sc["law"]["fracture_energy"]
    Ep, Q0 = 4 * G, 2 * Q                           # undrained E' = 4G; both wings
    lch = Ep * gf / ft**2
    lM = lambda t: 0.6152 * (Ep * Q0**3 / (12 * mu))**(1 / 6) * t**(2 / 3)     # (K4)
    pM = lambda t: 0.62 * (12 * mu * Q0 * Ep)**0.5 / (2.1 * (12 * mu * Q0 / Ep)**0.5 * lM(t))**0.5
    L1 = lambda t: 0.65 * (G * Q**3 / (mu * 0.5))**(1 / 6) * t**(2 / 3)         # (K1), ν = ½
    pK3 = lambda t: 1.97 * (G**3 * Q * mu / (0.5**3 * L1(t)**2))**0.25         # (K3)
    rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(open(os.path.join(d, "tip.csv")))]
    adv, steps, jumps = collections.Counter(), set(), []
    for a, b in zip([None] + rows, rows):
        steps.add(int(b["step"]))
        if b["advance"] > 0:
            adv[int(b["step"])] += 1
            jumps.append((b["time"], a, b))
    n = collections.Counter(min(adv[s], 2) for s in steps)
    late = [(t, a, b) for t, a, b in jumps if t >= 4.0]
    dm = [b["mouth_pressure"] - a["mouth_pressure"] for _, a, b in late]
    rel = [(b["mouth_pressure"] / a["mouth_pressure"] - 1) * 100 for _, a, b in late]
    dn = [b["notch_pressure"] - a["notch_pressure"] for _, a, b in late]
    gr = [(b["mouth_pressure"] / a["mouth_pressure"] - 1) / (-2 * (b["crack_length"] - a["crack_length"]) / (0.5 * (a["crack_length"] + b["crack_length"])))
          for _, a, b in late if b["crack_length"] > a["crack_length"]]
    # The drop of each advance cycle: from the solve before the advance to the
    # lowest mouth pressure before the next advance (the inserted segment may
    # keep opening over the following steps), relative to the mean decay
    # p ∝ t^(-1/3) of both (K3) and the M-vertex over the same interval, at
    # t ≥ 4 s (advances followed by another one).
    cyc = []
    idx = [i for i, r in enumerate(rows) if r["advance"] > 0]
    for i, j in zip(idx, idx[1:]):
        if rows[i]["time"] >= 4.0:
            b = rows[i - 1]
            low = min(rows[i:j], key=lambda r: r["mouth_pressure"] * r["time"]**(1 / 3))
            cyc.append((low["mouth_pressure"] / b["mouth_pressure"] * (low["time"] / b["time"])**(1 / 3) - 1) * 100)
    near = []
    for tt in (4, 8, 12, 16):
        t, a, b = min(late, key=lambda j: abs(j[0] - tt))
        near.append(f"{(b['mouth_pressure'] / a['mouth_pressure'] - 1) * 100:+.2f}")
    win = [r for r in rows if r["time"] >= 4.0]
    gm = lambda f, k: math.exp(sum(math.log(r[k] / f(r["time"])) for r in win) / len(win))
    rng = lambda v, f: f"{f(min(v))}…{f(max(v))}"
    out.append((-ds, ft, ins, f"| {ds:g} | {ft / 1e6:g} | {lch / ds:.2f} | {ins} | {n[0]} / {n[1]} / {n[2]} | {sum(x < 0 for x in dm)} of {len(dm)} "
                f"| {rng(dm, lambda x: f'{x / 1e3:+.1f}')} | {rng(rel, lambda x: f'{x:+.2f}')} | {rng(dn, lambda x: f'{x / 1e3:+.1f}')} "
                f"| {rng(gr, lambda x: f'{x:.2f}')} | {' / '.join(near)} | {rng(cyc, lambda x: f'{x:+.2f}')} | {gm(pM, 'mouth_pressure'):.3f} | {gm(pK3, 'mouth_pressure'):.3f} | {gm(lM, 'crack_length'):.3f} |"))
for *_, line in sorted(out):
    print(line)
PY
