#!/usr/bin/env python3
"""The numpy reference of issue 26 item 1: the global fiber bundle's bursts
under the quasi-static extremal drive, with no kernel, log or CSV.

Sort the thresholds; F_k = (N - k) x_(k); a burst runs from one record of F
(F_k at least the running maximum) to the next, and the last burst takes
every fiber from the last record on. src/solvers/fiber_bundle/records.rs is
the same algorithm in Rust (the floor of `rupture bench fbm`); the thresholds
here come from numpy's generator, so the bursts agree in distribution, not
one by one.

Usage: python3 benches/fbm_numpy.py N [SEED]
Prints one JSON line: fibers, bursts, events, the largest burst, and the CPU
time (time.process_time) of one call of draw + sort + records, as a
standalone program pays it (its arrays touched for the first time).
"""
import json
import sys
import time

import numpy as np


def bursts(n, seed):
    """Burst sizes, in order, of an N-fiber uniform bundle."""
    x = np.sort(np.random.default_rng(seed).random(n))
    force = (n - np.arange(n)) * x
    records = np.flatnonzero(force >= np.maximum.accumulate(force))
    return np.diff(np.append(records, n))


def main():
    n = int(sys.argv[1])
    seed = int(sys.argv[2]) if len(sys.argv) > 2 else 1
    t0 = time.process_time()
    sizes = bursts(n, seed)
    cpu = time.process_time() - t0
    print(json.dumps({
        "fibers": n,
        "bursts": int(sizes.size),
        "events": int(sizes.sum()),
        "largest": int(sizes.max()),
        "cpu_ms": cpu * 1e3,
    }))


if __name__ == "__main__":
    main()
