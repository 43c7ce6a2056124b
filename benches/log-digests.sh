#!/usr/bin/env bash
# The SHA-256 of the event log of every built-in smoke scenario and of the
# paper cases named by the redesign issue, one line per scenario:
#   <sha256>  <scenario>  <ticks> ticks  <events> events
# taken of the log without its checkpoint frames (the events; a log written
# before checkpoints existed hashes the same), then, after a comment line,
#   <sha256>  <scenario>  file
# the hash of the file as written, checkpoint frames included.
# A refactoring that moves only code must leave every line unchanged:
#   benches/log-digests.sh > /tmp/after.txt && diff benches/log-digests.txt /tmp/after.txt
# (the committed benches/log-digests.txt is the reference; regenerate it only
# when a change of the logs is intended, and say so in the commit).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
exe=target/release/rupture
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
scenarios=(
    lattice_flux_smoke lattice_extremal_smoke kgd_cohesive_smoke
    fem_dynamic_hydraulic_smoke fem_dynamic_mechanical_smoke
    fbm_local fbm_weibull fbm_schedule fbm_global
    beam_debond_dynamic beam_fig19_mid lattice_flux_dynamic kgd_fig5
    crack_path_kink crack_path_saturated crack_path_kgd_smoke crack_path_kgd_half_smoke
    crack_path_dynamic_hydraulic_smoke crack_path_dynamic_mechanical_smoke
)
# The log without its checkpoint frames (frame = len u32 · crc u32 · payload;
# a checkpoint's payload starts with its bincode variant index, 4).
strip_checkpoints='
import sys
b = open(sys.argv[1], "rb").read()
out, at = bytearray(b[:12]), 12
while at < len(b):
    n = int.from_bytes(b[at:at + 4], "little")
    if b[at + 8] != 4:
        out += b[at:at + 8 + n]
    at += 8 + n
sys.stdout.buffer.write(out)
'
files=()
for s in "${scenarios[@]}"; do
    "$exe" run "$s" --out "$out/$s" --quiet > /dev/null
    digest=$(python3 -c "$strip_checkpoints" "$out/$s/events.rlog" | sha256sum | cut -d' ' -f1)
    ticks=$(python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(d['ticks'], 'ticks ', d['events'], 'events')" "$out/$s/summary.json")
    echo "$digest  $s  $ticks"
    files+=("$(sha256sum "$out/$s/events.rlog" | cut -d' ' -f1)  $s  file")
done
echo "# the files, checkpoint frames included"
printf '%s\n' "${files[@]}"
