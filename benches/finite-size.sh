#!/usr/bin/env bash
# Fig. 1 by finite-size scaling: the ensembles of the slow (1e-5) and the
# fast (1e-3) rate at L = 16, 32, 64 (`rupture figure finite-size`, which
# stops each run at breakdown), then the window fits of the L = 64 ensembles
# (`rupture stats --window`): the tables of docs/results.md, "Finite-size
# scaling". About 25 min of CPU for 32 realizations per rate and size.
#   bash benches/finite-size.sh [REALIZATIONS] [OUT] > /tmp/finite-size.md
# OUT keeps the ensembles (a second call with more realizations extends them).
set -euo pipefail
cd "$(dirname "$0")/.."
n=${1:-32}
out=${2:-runs/figure-finite-size}
cargo build --release --quiet
exe=target/release/rupture
"$exe" figure finite-size --realizations "$n" --bootstrap 1000 --out "$out" --quiet > /dev/null
cat "$out/finite_size.md"
echo
echo "| rate | L | window | avalanches | pure power law α, s_min, tail, CSN p | vs exponential | vs lognormal | cut-off fit (α, λ), LR vs pure |"
echo "|---|---|---|---|---|---|---|---|"
for rate in 1e-5 1e-3; do
    for w in pre-peak plateau; do
        "$exe" stats "$out/lattice_injection_qs_$rate/L64" --window "$w" --bootstrap 1000 2> /dev/null |
            awk -v rate="$rate" -v w="$w" '
                /in the window/ { n = $(NF - 6) }
                /^size: / && !pure { pure = $0 }
                /^size, s ≥/ { cut = $0 }
                END {
                    match(pure, /alpha = [0-9.]+ ± [0-9.]+, x_min = [0-9]+, tail [0-9]+ of [0-9]+/); a = substr(pure, RSTART, RLENGTH)
                    match(pure, /bootstrap p = [0-9.]+/); p = substr(pure, RSTART + 14, RLENGTH - 14)
                    match(pure, /vs exponential: R = [-0-9.]+, p = [0-9.]+ \([a-z_ ]+\)/); e = substr(pure, RSTART + 16, RLENGTH - 16)
                    match(pure, /vs lognormal: R = [-0-9.]+, p = [0-9.]+ \([a-z_ ()-]+\)/); l = substr(pure, RSTART + 14, RLENGTH - 14)
                    match(cut, /exponential cut-off alpha = [0-9.]+, lambda = [0-9.e-]+; vs pure power law: R = [-0-9.]+, p = [0-9.]+/); c = substr(cut, RSTART + 20, RLENGTH - 20)
                    printf "| %s | 64 | %s | %s | %s, p = %s | %s | %s | %s |\n", rate, w, n, a, p, e, l, c
                }'
    done
done
