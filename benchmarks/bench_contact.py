"""Contact neighbour search: cost per element from 1e3 to 1e6 elements, and rebuilds per 1000
steps (not a test; results in docs/performance.md).

    NUMBA_NUM_THREADS=1 python benchmarks/bench_contact.py [--max 1000000] [--repeat 3]

Lattice: regular hexagonal (link length 2R, R = 1 mm, plane strain), every centre displaced by
a uniform random vector of up to 0.05 R per component. Cutoff = contact range 2R + skin 0.2R.
Two cases: all lattice links intact (excluded; the search finds almost nothing, so this is the
pure binning + scan cost) and all links broken (no exclusions; ~3 candidate pairs per element).

Rebuilds: a 1e4-element lattice of steel (E = 200 GPa, nu = 0.2, rho = 8000 kg/m^3, plane
strain c_p = 5270 m/s), dt = 0.5 x sqrt(3)/2 x 2R / c_p = 1.64e-7 s, velocity field of a body
flying apart radially, v = v_max (x - x_c) / max|x - x_c| (the fastest element at v_max);
positions advance x += v dt for 1000 steps and the list is rebuilt whenever the largest
displacement since the last build exceeds skin/2. Expected: a rebuild every
floor(skin / (2 v_max dt)) + 1 steps (the first step past skin/2), i.e. about
1000 v_max dt / (skin/2), and never more than one per step.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from impactdem.engine.neighbours import candidate_pairs, exclusion_csr, needs_rebuild

R = 1e-3
C_P = 5270.0
DT = 0.5 * math.sqrt(3.0) / 2.0 * 2.0 * R / C_P


def hex_lattice(n_target: int, rng) -> tuple[np.ndarray, np.ndarray]:
    """About n_target points of a square patch of the hexagonal lattice, jittered, and its
    links (pairs at distance 2R in the unjittered lattice)."""
    side = int(math.sqrt(n_target * math.sqrt(3.0) / 2.0)) or 1
    cols = max(1, int(round(n_target / side)))
    k, m = np.meshgrid(np.arange(cols), np.arange(side), indexing="ij")
    x = np.stack([(k + 0.5) * math.sqrt(3.0) * R, (2 * m + (k % 2)) * R], axis=-1).reshape(-1, 2)
    empty = np.zeros(x.shape[0] + 1, dtype=np.int64), np.zeros(0, dtype=np.int64)
    links = candidate_pairs(x, 2.0 * R * 1.01, *empty)
    x = x + rng.uniform(-0.05, 0.05, x.shape) * R
    return x, links


def time_search(n: int, repeat: int, rng) -> dict:
    x, links = hex_lattice(n, rng)
    cutoff = 2.0 * R + 0.2 * R
    out = {"n": x.shape[0], "links": links.shape[0]}
    for name, (ptr, idx) in (("intact", exclusion_csr(x.shape[0], links)),
                             ("broken", (np.zeros(x.shape[0] + 1, dtype=np.int64),
                                         np.zeros(0, dtype=np.int64)))):
        best = math.inf
        for _ in range(repeat):
            t0 = time.perf_counter()
            pairs = candidate_pairs(x, cutoff, ptr, idx)
            best = min(best, time.perf_counter() - t0)
        out[name] = (best, pairs.shape[0])
    return out


def count_rebuilds(v_max: float, skin: float, rng, n: int = 10_000, steps: int = 1000) -> int:
    x, _ = hex_lattice(n, rng)
    c = x.mean(axis=0)
    rel = x - c
    v = v_max * rel / np.linalg.norm(rel, axis=1).max()
    x_ref = x.copy()
    rebuilds = 0
    for _ in range(steps):
        x += v * DT
        if needs_rebuild(x, x_ref, skin):
            x_ref[:] = x
            rebuilds += 1
    return rebuilds


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--max", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    rng = np.random.default_rng(1)
    candidate_pairs(np.zeros((2, 2)), 1.0, np.zeros(3, dtype=np.int64),
                    np.zeros(0, dtype=np.int64))  # compile
    print("| elements | links | intact: ns / element | pairs | broken: ns / element | pairs |")
    print("|---|---|---|---|---|---|")
    n = 1000
    while n <= args.max:
        r = time_search(n, args.repeat if n < 500_000 else 1, rng)
        ti, pi = r["intact"]
        tb, pb = r["broken"]
        print(f"| {r['n']:,} | {r['links']:,} | {1e9 * ti / r['n']:.0f} | {pi:,} | "
              f"{1e9 * tb / r['n']:.0f} | {pb:,} |")
        n *= 10
    # sparse cells: the same lattice of 1e5 plus one element 1e4 body sizes away
    x, links = hex_lattice(100_000, rng)
    x = np.concatenate([x, [[1e4 * np.ptp(x[:, 0]), 0.0]]])
    ptr, idx = exclusion_csr(x.shape[0], links)
    best = math.inf
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        candidate_pairs(x, 2.2 * R, ptr, idx)
        best = min(best, time.perf_counter() - t0)
    print(f"\nsparse cells (1e5 lattice + 1 element 1e4 body sizes away), intact: "
          f"{1e9 * best / x.shape[0]:.0f} ns / element")
    print()
    print(f"dt = {DT:.3g} s; rebuilds per 1000 steps "
          f"(expected 1000 // (floor(skin / (2 v_max dt)) + 1))")
    print("| v_max [m/s] | skin / R | rebuilds | expected |")
    print("|---|---|---|---|")
    for v_max in (10.0, 100.0, 350.0):
        for skin_r in (0.1, 0.2, 0.5):
            skin = skin_r * R
            got = count_rebuilds(v_max, skin, rng)
            expect = 1000 // (math.floor(skin / (2 * v_max * DT)) + 1)
            print(f"| {v_max:g} | {skin_r:g} | {got} | {expect} |")


if __name__ == "__main__":
    main()
