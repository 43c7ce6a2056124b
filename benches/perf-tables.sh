#!/usr/bin/env bash
# The tables of docs/performance.md, measured anew and printed as Markdown.
#
#   bash benches/perf-tables.sh [--quick] [--only lattice|scaling|ensemble|fbm|runs|cohesive|kgd|counts]...
#
# Sections (default: lattice, default, ensemble, fbm, runs; `cohesive`, `kgd`, `counts` only when asked for):
#   lattice   `rupture bench lattice --ticks 10 --repeat 3` at L = 16, 32, 64
#             (policy `all` and `extremal`) and L = 128 (`all`, --repeat 1
#             --no-baseline)                                  ≈ 15 min
#   default   the default run's own case (lattice_flux_dynamic is
#             lattice_flux_smoke at L = 64, 120 ticks, dynamic) through
#             `rupture bench lattice`, against the quasi-static twin of
#             the same case                                   ≈ 2 min
#   ensemble  `rupture bench ensemble` on the three Fig. 1 scenarios,
#             8 realizations, 1 and 2 workers                 ≈ 5 min
#   fbm       `rupture bench fbm` at 10⁶ and 10⁷ fibers (the run's log,
#             600 MB at 10⁷, goes to the script's temporary folder), then
#             the issue's numpy program (benches/fbm_numpy.py; PYTHON= a
#             python with numpy, else RUPTURE_POWERLAW_PYTHON, else
#             target/powerlaw-venv) against `rupture run fbm_global`, whole
#             processes, with the ratio to the issue's goal    ≈ 2 min
#   runs      whole commands timed: the default run, its `rupture view`,
#             fbm_global, the seed-1 Fig. 1 run at 1e-4 and its replay,
#             kgd_cohesive, `rupture figure injection-rate`   ≈ 20 min
#   cohesive  `rupture --log debug run kgd_cohesive`: CPU time, converged
#             solves, crack iterations, sparse and dense factorizations and
#             sparse solves, counted from its debug lines ≈ 20 s CPU
#   kgd       `rupture bench crack-path-kgd`: crack_path_kgd_smoke and its
#             half model crack_path_kgd_half_smoke against
#             kgd_cohesive_smoke over the same 1 s, CPU times, ratio, and
#             the crack path's solves, iterations, assemblies and
#             factorizations (machine-independent)             ≈ 20 s CPU
#   scaling   `rupture bench lattice --ticks 10 --repeat 1 --no-baseline` at
#             L = 64, 128, 256 (≈ 1–4 min, 2.6 GB): CPU per rupture event with
#             the refactorizations, per new column of W, memory against the
#             factor, and the run's peak by phase of the build and the ticks
#             (only when asked for)
#   counts    benches/lattice-counts.sh (callgrind, needs valgrind) ≈ 7 min
# --quick runs every selected section on small cases (seconds, not minutes)
# to check that the script and its tables work; its numbers mean nothing.
#
# Times are wall clock on whatever the machine is doing: run it on an idle
# machine and say so next to the tables. Needs python3 (to read the JSON line
# the benches print last).
set -euo pipefail
cd "$(dirname "$0")/.."

quick=0 sections=()
while [ $# -gt 0 ]; do
    case "$1" in
        --quick) quick=1; shift ;;
        --only) sections+=("$2"); shift 2 ;;
        *) echo "unknown argument $1 (valid: --quick, --only lattice|scaling|default|ensemble|fbm|runs|cohesive|kgd|counts)" >&2; exit 2 ;;
    esac
done
[ ${#sections[@]} -gt 0 ] || sections=(lattice default ensemble fbm runs)
for s in "${sections[@]}"; do
    case "$s" in lattice|scaling|default|ensemble|fbm|runs|cohesive|kgd|counts) ;; *) echo "unknown section $s" >&2; exit 2 ;; esac
done
command -v python3 >/dev/null || { echo "python3 is not installed" >&2; exit 2; }

# RUPTURE=path/to/rupture uses that binary instead of building one.
if [ -n "${RUPTURE:-}" ]; then exe=$RUPTURE; else cargo build --release --quiet; exe=target/release/rupture; fi
tmp=$(mktemp -d "${TMPDIR:-/tmp}/rupture-perf.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
# Markdown rows from the JSON line of `rupture bench lattice|ensemble`.
cat >"$tmp/row.py" <<'EOF'
import json, sys

lines = [line for line in sys.stdin.read().splitlines() if line.strip()]
b = json.loads(lines[-1])


def f(x, digits):
    return "—" if x is None else f"{x:.{digits}f}"


if sys.argv[1] == "lattice":
    p = b["profile_incremental"]
    cells = [
        str(b["size"]),
        f"{b['dofs']:,}".replace(",", " "),
        sys.argv[2],
        f"{b['events'] / b['iterations']:.0f}",
        f(b["iteration_ms_incremental"], 3),
        f(b["iteration_ms_refactor"], 2),
        f(b["solve_ms"], 3),
        f(b["iteration_over_solve"], 2),
        f(b["iteration_over_own_solve"], 2),
        f(b["cpu_iteration_over_solve"], 2),
        f(b["speedup"], 1),
        f"{p['certified']} of {p['low_rank_solves']}",
    ]
elif sys.argv[1] == "default":
    p = b["profile_incremental"]
    n = p["solves"]
    cells = [
        sys.argv[2],
        str(n),
        f"{p['certified']} of {p['low_rank_solves']}",
        str(p["refinement_steps"]),
        f(b["iteration_ms_incremental"], 2),
        f(1e3 * p["check_s"] / n, 2),
        f(b["solve_ms"], 2),
        f(b["iteration_over_solve"], 2),
    ]
elif sys.argv[1] == "fbm":
    # Several calls, one JSON line each: every CPU time is the best of them
    # (noise on a shared machine only ever adds time), the ratios of the bests.
    calls = [json.loads(line) for line in lines]
    b = dict(calls[0])
    for key in ("floor_cpu_ms", "run_cpu_ms", "log_only_cpu_ms"):
        values = [c[key] for c in calls if c.get(key) is not None]
        b[key] = min(values) if values else None
    known = lambda *keys: all(b[k] is not None for k in keys)
    b["ratio"] = b["run_cpu_ms"] / b["floor_cpu_ms"] if known("run_cpu_ms", "floor_cpu_ms") and b["floor_cpu_ms"] > 0 else None
    both = b["floor_cpu_ms"] + b["log_only_cpu_ms"] if known("floor_cpu_ms", "log_only_cpu_ms") else None
    b["same_bursts"] = all(c["same_bursts"] for c in calls)
    b["run_peak_bytes_per_fiber"] = max(c["run_peak_bytes_per_fiber"] or 0 for c in calls)
    cells = [
        f"{b['fibers']:,}".replace(",", " "),
        f"{b['avalanches_run']:,}".replace(",", " "),
        f"{b['log_bytes'] / 1e6:.0f} MB",
        f(b["floor_cpu_ms"], 0),
        f(b["run_cpu_ms"], 0),
        f(b["ratio"], 1),
        f(b["log_only_cpu_ms"], 0),
        f(b["run_cpu_ms"] / both if both and b["run_cpu_ms"] is not None else None, 1),
        f(b["floor_peak_bytes_per_fiber"], 1),
        f(b["run_peak_bytes_per_fiber"], 1),
        "yes" if b["same_bursts"] else "**no**",
    ]
else:
    cells = [
        f"`{b['scenario']}`",
        str(b["realizations"]),
        f"{b['realizations_per_minute_1']:.1f} / min",
        f"{b['realizations_per_minute_jobs']:.1f} / min",
        f(b["speedup"], 2),
        f(b["parallel_efficiency"], 2),
        f(b["cpu_efficiency"], 2),
        "yes" if b["identical"] else "**no**",
    ]
print("| " + " | ".join(cells) + " |")
EOF

# Whole-process CPU time (user + sys, getrusage of the child) of the numpy
# program and of a rupture run, one JSON line per pair; `--row` turns the
# lines of several pairs into one Markdown row of the bests.
cat >"$tmp/whole.py" <<'EOF'
import json, os, resource, subprocess, sys


def cpu_ms(cmd):
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    used = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return out, used * 1e3


if sys.argv[1] == "--row":
    calls = [json.loads(line) for line in sys.stdin if line.strip()]
    best = lambda key: min(c[key] for c in calls)
    c = calls[0]
    cells = [
        f"{c['fibers']:,}".replace(",", " "),
        f"{c['numpy_bursts']:,}".replace(",", " "),
        f"{best('numpy_compute_ms'):.0f}",
        f"{best('numpy_process_ms'):.0f}",
        f"{c['rupture_bursts']:,}".replace(",", " "),
        f"{best('rupture_process_ms'):.0f}",
        f"{best('rupture_process_ms') / best('numpy_process_ms'):.2f}",
    ]
    # Issue 26's goal: within 1.5x of numpy at 10^6 fibers, 2x at 10^7.
    goal = 1.5 if c["fibers"] <= 1_000_000 else 2.0
    met = best("rupture_process_ms") / best("numpy_process_ms") <= goal
    cells.append(f"{goal} ({'met' if met else '**not met**'})")
    print("| " + " | ".join(cells) + " |")
else:
    cut = sys.argv.index("--")
    numpy_cmd, rupture_cmd = sys.argv[1:cut], sys.argv[cut + 1:]
    out, numpy_ms = cpu_ms(numpy_cmd)
    numpy = json.loads(out.strip().splitlines()[-1])
    _, rupture_ms = cpu_ms(rupture_cmd)
    out_dir = rupture_cmd[rupture_cmd.index("--out") + 1]
    with open(os.path.join(out_dir, "avalanches.csv")) as f:
        rupture_bursts = sum(1 for _ in f) - 1
    print(json.dumps({
        "fibers": numpy["fibers"],
        "numpy_bursts": numpy["bursts"],
        "numpy_compute_ms": numpy["cpu_ms"],
        "numpy_process_ms": numpy_ms,
        "rupture_bursts": rupture_bursts,
        "rupture_process_ms": rupture_ms,
    }))
EOF

wanted() { local s; for s in "${sections[@]}"; do [ "$s" = "$1" ] && return 0; done; return 1; }

# The last line a bench prints is its JSON.
last_json() { "$@" 2>/dev/null | tail -n 1; }

lattice_row() { # policy, then the bench's arguments
    local policy=$1; shift
    local sets=()
    [ "$policy" = all ] || sets=(--set "cascade.policy=\"$policy\"")
    last_json "$exe" bench lattice "$@" "${sets[@]}" | python3 "$tmp/row.py" lattice "$policy"
}

if wanted lattice; then
    echo "### rupture bench lattice"
    echo
    echo "| L | unknowns | policy | ruptures per iteration | incremental ms/iteration | refactor ms/iteration | one solve, ms | incremental / one solve | incremental / own solve | CPU time: incremental / one solve | speedup over refactor | low-rank solves certified |"
    echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
    if [ $quick = 1 ]; then
        for policy in all extremal; do
            lattice_row "$policy" --size 8 --ticks 2 --repeat 1
        done
    else
        for size in 16 32 64; do
            for policy in all extremal; do
                lattice_row "$policy" --size "$size" --ticks 10 --repeat 3
            done
        done
        lattice_row all --size 128 --ticks 10 --repeat 1 --no-baseline
    fi
    echo
fi

if wanted scaling; then
    echo "### rupture bench lattice: scaling to L = 256"
    echo
    echo "| L | unknowns | events | refactorizations | CPU ms per event | exponent in n | one solve, CPU ms | new columns | ms per new column | factor MB | run peak RSS MB | RSS / factor |"
    echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
    if [ $quick = 1 ]; then sizes=(8 16); else sizes=(64 128 256); fi
    for size in "${sizes[@]}"; do
        last_json "$exe" bench lattice --size "$size" --ticks 10 --repeat 1 --no-baseline
    done > "$tmp/scaling.jsonl"
    python3 -c '
import json, math, sys
prev = None
fmt = lambda x, d: "—" if x is None else f"{x:.{d}f}"
for line in sys.stdin:
    b = json.loads(line)
    p = b["profile_incremental"]
    cpu, dofs, fb = b["cpu_ms_per_event"], b["dofs"], b["factor_bytes"]
    exp = "—"
    if prev and cpu and prev[1]:
        exp = fmt(math.log(cpu / prev[1]) / math.log(dofs / prev[0]), 2)
    nc = p["new_columns"]
    col = p["columns_s"] * 1e3 / nc if nc else None
    rss = b["run_rss_increment"]
    cells = [b["size"], dofs, b["events"], p["refactorizations"], fmt(cpu, 3), exp,
             fmt(b["cpu_solve_ms"], 1), nc, fmt(col, 3), fmt(fb / 1e6, 1),
             fmt(rss and rss / 1e6, 1), fmt(rss and rss / fb, 2)]
    print("| " + " | ".join(str(c) for c in cells) + " |")
    prev = (dofs, cpu)
' < "$tmp/scaling.jsonl"
    echo
    echo "The run's peak resident set by phase, MB (over the factor in parentheses):"
    echo
    python3 -c '
import json, sys
rows = [json.loads(line) for line in sys.stdin]
names = [n for n, _ in rows[0]["build_phases"]] if rows else []
print("| L | " + " | ".join("build: " + n for n in names) + " | the ticks |")
print("|---" * (len(names) + 2) + "|")
for b in rows:
    fb = b["factor_bytes"]
    cell = lambda x: "—" if x is None else f"{x / 1e6:.1f} ({x / fb:.2f})"
    cells = [cell(v) for _, v in b["build_phases"]] + [cell(b["ticks_rss_increment"])]
    print("| " + " | ".join([str(b["size"])] + cells) + " |")
' < "$tmp/scaling.jsonl"
    echo
fi

if wanted default; then
    echo "### The default run's case in rupture bench lattice"
    echo
    echo "| analysis | solves | low-rank solves certified | refinement steps | incremental ms/solve | of which checks and refinement | one solve, ms | incremental / one solve |"
    echo "|---|---|---|---|---|---|---|---|"
    if [ $quick = 1 ]; then size=8 ticks=4; else size=64 ticks=120; fi
    for analysis in dynamic quasistatic; do
        last_json "$exe" bench lattice --size $size --ticks $ticks --no-baseline \
            --set "lattice.analysis=\"$analysis\"" | python3 "$tmp/row.py" default "$analysis"
    done
    echo
fi

if wanted ensemble; then
    echo "### rupture bench ensemble"
    echo
    echo "| scenario | realizations | 1 worker | 2 workers | speedup | parallel efficiency | CPU-time efficiency | identical |"
    echo "|---|---|---|---|---|---|---|---|"
    if [ $quick = 1 ]; then
        scenarios=(lattice_flux_smoke) n=2
    else
        scenarios=(lattice_injection_qs_1e-5 lattice_injection_qs_1e-4 lattice_injection_qs_1e-3) n=8
    fi
    for s in "${scenarios[@]}"; do
        last_json "$exe" bench ensemble --scenario "$s" --realizations "$n" --jobs 2 |
            python3 "$tmp/row.py" ensemble
    done
    echo
fi

if wanted fbm; then
    echo "### rupture bench fbm"
    echo
    echo "| fibers | avalanches | log | floor CPU ms | run CPU ms | run / floor | log alone CPU ms | run / (floor + log alone) | floor peak B/fiber | run peak B/fiber | same bursts |"
    echo "|---|---|---|---|---|---|---|---|---|---|---|"
    if [ $quick = 1 ]; then sizes=(10000); else sizes=(1000000 10000000); fi
    # FBM_REPEAT calls per size (default 3): the CPU times are the best of them.
    for n in "${sizes[@]}"; do
        for _ in $(seq "${FBM_REPEAT:-3}"); do
            last_json env TMPDIR="$tmp" "$exe" bench fbm --fibers "$n"
        done | python3 "$tmp/row.py" fbm
    done
    echo
    # The issue's own measure: whole processes, the numpy program against
    # `rupture run fbm_global`, CPU time (user + sys) of each process.
    # A python with numpy: PYTHON, else RUPTURE_POWERLAW_PYTHON (as in CI),
    # else the power-law venv of target/, else python3.
    py=${PYTHON:-${RUPTURE_POWERLAW_PYTHON:-}}
    if [ -z "$py" ]; then
        if [ -x target/powerlaw-venv/bin/python ]; then py=target/powerlaw-venv/bin/python; else py=python3; fi
    fi
    if "$py" -c 'import numpy' 2>/dev/null; then
        echo '#### Whole processes: the numpy program against `rupture run fbm_global`'
        echo
        echo "| fibers | numpy bursts | numpy: its computation CPU ms | numpy process CPU ms | rupture bursts | rupture process CPU ms | rupture / numpy process | goal |"
        echo "|---|---|---|---|---|---|---|---|"
        for n in "${sizes[@]}"; do
            for _ in $(seq "${FBM_REPEAT:-3}"); do
                rm -rf "$tmp/fbm-whole"
                python3 "$tmp/whole.py" "$py" benches/fbm_numpy.py "$n" -- \
                    "$exe" run fbm_global --set "fiber_bundle.fibers=$n" --out "$tmp/fbm-whole" --quiet
            done | python3 "$tmp/whole.py" --row
        done
        rm -rf "$tmp/fbm-whole"
        echo
    else
        echo "(the numpy comparison needs numpy in $py: PYTHON=path/to/python)"
        echo
    fi
fi

# One row of the runs table: label, then the command (run from the repository root).
timed() {
    local label=$1; shift
    local t0 t1
    t0=$(date +%s.%N)
    "$@" >/dev/null 2>"$tmp/stderr" || { cat "$tmp/stderr" >&2; echo "| $label | failed |"; return; }
    t1=$(date +%s.%N)
    python3 -c 'import sys; print(f"| {sys.argv[1]} | {float(sys.argv[3]) - float(sys.argv[2]):.1f} s |")' "$label" "$t0" "$t1"
}

if wanted runs; then
    echo "### Whole commands"
    echo
    echo "| command | wall time |"
    echo "|---|---|"
    if [ $quick = 1 ]; then
        timed '`rupture run lattice_flux_smoke`' "$exe" run lattice_flux_smoke --out "$tmp/default" --quiet
        timed '`rupture view` of it' "$exe" view "$tmp/default" --out "$tmp/view.html"
        timed '`rupture run fbm_local`' "$exe" run fbm_local --out "$tmp/fbm" --quiet
        timed '`rupture run kgd_cohesive_smoke`' "$exe" run kgd_cohesive_smoke --out "$tmp/kgd" --quiet
        timed '`rupture replay` of the kgd_cohesive_smoke log' "$exe" replay "$tmp/kgd"
    else
        timed '`rupture run` (the default, `lattice_flux_dynamic`, with its twin)' "$exe" run --out "$tmp/default" --quiet
        timed '`rupture view runs/lattice_flux_dynamic` (120 frames)' "$exe" view "$tmp/default" --out "$tmp/view.html"
        timed '`rupture run fbm_global` (10⁶ fibers)' "$exe" run fbm_global --out "$tmp/fbm" --quiet
        timed '`rupture run lattice_injection_qs_1e-4` (seed 1)' "$exe" run lattice_injection_qs_1e-4 --out "$tmp/fig1" --quiet
        timed '`rupture replay runs/lattice_injection_qs_1e-4`' "$exe" replay "$tmp/fig1"
        timed '`rupture run kgd_cohesive`' "$exe" run kgd_cohesive --out "$tmp/kgd" --quiet
        timed '`rupture figure injection-rate` (80 realizations per rate, 500 bootstrap replicates)' \
            "$exe" figure injection-rate --out "$tmp/figure" --bootstrap 500
    fi
    if [ -f "$tmp/view.html" ]; then
        echo
        python3 -c 'import os, sys; print(f"view.html of the first run: {os.path.getsize(sys.argv[1]) / 1e6:.1f} MB")' "$tmp/view.html"
    fi
    echo
fi

if wanted cohesive; then
    echo "### The cohesive FEM's crack iterations"
    echo
    if [ $quick = 1 ]; then scen=kgd_cohesive_smoke; else scen=kgd_cohesive; fi
    python3 - "$exe" "$scen" "$tmp/cohesive" <<'PY'
import re, resource, subprocess, sys
exe, scen, out = sys.argv[1:4]
before = resource.getrusage(resource.RUSAGE_CHILDREN)
p = subprocess.run([exe, "--log", "debug", "run", scen, "--out", out, "--quiet"],
                   capture_output=True, text=True, check=True)
after = resource.getrusage(resource.RUSAGE_CHILDREN)
cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
solves = iterations = 0
sparse = dense = 0
condensed = None
for line in p.stderr.splitlines():
    m = re.search(r"crack iteration converged .*iterations=(\d+) sparse_solves=(\d+) dense_factorizations=(\d+)", line)
    if m:
        solves += 1
        iterations += int(m.group(1)) + 1
        sparse, dense = int(m.group(2)), int(m.group(3))
    m = re.search(r"condensed crack-line system interface=(\d+)", line)
    if m:
        condensed = int(m.group(1))
print("| scenario | CPU time | converged solves | crack iterations | sparse refactorizations | dense crack-line factorizations | sparse solves |")
print("|---|---|---|---|---|---|---|")
if condensed is None:
    print(f"| `{scen}` (direct) | {cpu:.1f} s | {solves} | {iterations} | {iterations} | 0 | {iterations} |")
else:
    print(f"| `{scen}` (condensed, {condensed} crack-line unknowns) | {cpu:.1f} s | {solves} | {iterations} | 0 (1 factorization) | {dense} | {sparse} |")
PY
    echo
fi

if wanted kgd; then
    echo "### The hydraulic crack-path KGD against the cohesive FEM"
    echo
    # --quick: the first tick only.
    if [ $quick = 1 ]; then args=(--set drive.end_time=0.2); else args=(); fi
    "$exe" bench crack-path-kgd "${args[@]}" | tail -n 1 | python3 -c '
import json, sys
b = json.loads(sys.stdin.read())
c = b["counts"]
def sec(ms):
    return "—" if ms is None else "%.2f s" % (ms / 1e3)
ratio = "—" if b["ratio"] is None else "%.0f×" % b["ratio"]
print("| run (first %g s) | CPU time | ratio | ticks | advances | solves | iterations | per solve | assemblies | symbolic | numeric factorizations | condensations | condensed iterations |" % b["end_time"])
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
print("| `%s` | %s | %s | %d | %d | %d | %d | %.1f | %d | %d | %d | %d | %d |" % (
    b["crack_path"], sec(b["crack_path_cpu_ms"]), ratio, b["ticks"], b["advances"],
    c["solves"], c["iterations"], b["iterations_per_solve"], c["assemblies"], c["symbolic"], c["numeric"],
    c["condensations"], c["condensed"]))
h = b.get("half")
if h:
    c = h["counts"]
    hr = "—" if h["ratio"] is None else "%.0f×" % h["ratio"]
    print("| `%s` | %s | %s | %d | %d | %d | %d | %.1f | %d | %d | %d | %d | %d |" % (
        h["crack_path"], sec(h["cpu_ms"]), hr, h["ticks"], h["advances"],
        c["solves"], c["iterations"], h["iterations_per_solve"], c["assemblies"], c["symbolic"], c["numeric"],
        c["condensations"], c["condensed"]))
print("| `%s` | %s | 1× | | | | | | | | | | |" % (b["cohesive"], sec(b["cohesive_cpu_ms"])))
'
    echo
fi

if wanted counts; then
    echo "### benches/lattice-counts.sh"
    echo
    if [ $quick = 1 ]; then args=(--size 8 --ticks 2); else args=(--size 64 --ticks 10 --ll 32); fi
    bash benches/lattice-counts.sh "${args[@]}" | python3 -c '
import re, sys
print("| per iteration (per solve for the yardstick) | instructions | MB from memory |")
print("|---|---|---|")
ratios = []
for line in sys.stdin:
    m = re.match(r"\s*(.+?)\s+([\d.]+) M instr\s+[\d.]+ k D1 misses\s+([\d.]+) MB from memory", line)
    if m:
        print(f"| {m.group(1).strip()} | {m.group(2)} M | {m.group(3)} |")
    elif line.startswith("iteration /"):
        if not ratios:
            print()
        ratios.append(line)
        print(line.rstrip() + "  ")
'
    echo
fi
