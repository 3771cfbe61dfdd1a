"""The elastic link law as a gather-free stencil on the regular block (issue 12, target 3): a
prototype measured beside the engine's link loop and a STREAM triad, in one run.

On the free elastic block of ``impactdem bench`` every link joins element i to i + o for one of
three offsets o (the link families: 1, and the column length and column length + 1; found from
the link list, not assumed) and, the block being uniform, a family's table row (k_n, k_s, L0,
s0) and reference vector X_ij are the same for all its links (checked). A link that is absent
(free surface, hole, broken link) is a 0 in the family's mask. The stencil then needs no link
list, no table and no X: per block of ``BLOCK`` elements it copies x of the block and its
forward halo into two rows (structure of arrays: LLVM does not vectorise the interleaved loads
of x (n, 2)), computes the
forward links of the three families into small L1-resident buffers (vectorised,
``error_model="numpy"``), adds them to f[i] and subtracts them from f[i + o] (contiguous loops).

Bytes it moves per link if nothing is reused from cache, counted as ``impactdem bench`` counts
the engine's 77 B: x read (16 B per element), f read + written (32 B per element), three masks
(3 B per element), shared by the ~3 links of an element: 51 / 3 = 17 B per link. The fraction of
the triad bound is then rate x 17 B / triad bandwidth (what it actually moves); the engine's
figure (rate x 77 B / bandwidth) is printed beside it for the same rate, which is *not* a
fraction of anything for the stencil (it counts bytes the stencil does not move).

Checked against the engine's loop: forces to 8 eps max|X| k (the engine's X[j] - X[i] carries
the round-off of the positions, which the stencil's one X_ij per family does not), energy to
1e-11 relative.

    NUMBA_NUM_THREADS=1 python benchmarks/bench_link_stencil.py [--links 1e6] [--repeat 9]
"""

from __future__ import annotations

import argparse
import math
import os

import numpy as np
from numba import njit

from impactdem.bench import BYTES_PER_LINK, _triad, bench_simulation, best_seconds
from impactdem.engine.schedule import link_schedule

BLOCK = 256
STENCIL_BYTES_PER_LINK = 51.0 / 3.0
_FM = {"nsz", "arcp", "contract", "reassoc"}


@njit(fastmath=_FM, error_model="numpy")
def stencil_forces(x, f, offs, masks, consts, tx, ty, xs):
    """f += elastic link forces of the three families; returns the link energy [J].

    offs (3,) element offsets, ascending; masks (3, n) uint8, 1 where link (i, i + o) exists;
    consts (3, 7): k_n [N/m], k_s [N/m], L0 [m], s0x, s0y, X_ij (2) [m]; tx, ty (3, BLOCK) and
    xs (2, BLOCK + max offset) scratch: x of the block and its forward halo as two rows (LLVM
    does not vectorise the interleaved loads of x (n, 2) itself)."""
    n = x.shape[0]
    e = 0.0
    for b0 in range(0, n, BLOCK):
        nh = min(BLOCK + offs[2], n - b0)
        for k in range(nh):
            xs[0, k] = x[b0 + k, 0]
            xs[1, k] = x[b0 + k, 1]
        for fam in range(3):
            o = offs[fam]
            kn = consts[fam, 0]
            ks = consts[fam, 1]
            L0 = consts[fam, 2]
            s0x = consts[fam, 3]
            s0y = consts[fam, 4]
            Xx = consts[fam, 5]
            Xy = consts[fam, 6]
            b1 = min(b0 + BLOCK, n - o)
            for i in range(b0, b1):  # forward links of the block: vectorised
                dx = xs[0, i - b0 + o] - xs[0, i - b0]
                dy = xs[1, i - b0 + o] - xs[1, i - b0]
                d = math.sqrt(dx * dx + dy * dy)
                dn = d - L0
                us = (dx - Xx) * s0x + (dy - Xy) * s0y
                fn = kn * dn / d
                fs = ks * us
                w = masks[fam, i]
                tx[fam, i - b0] = w * (fn * dx + fs * s0x)
                ty[fam, i - b0] = w * (fn * dy + fs * s0y)
                e += w * 0.5 * (kn * dn * dn + ks * us * us)
            for i in range(b0, b1):
                f[i, 0] += tx[fam, i - b0]
                f[i, 1] += ty[fam, i - b0]
            for i in range(b0, b1):
                f[i + o, 0] -= tx[fam, i - b0]
                f[i + o, 1] -= ty[fam, i - b0]
    return e


def families(links, X, table):
    """(offs, masks, consts) of a regular block; SystemExit if the links are not a stencil."""
    n = X.shape[0]
    off = links[:, 1] - links[:, 0]
    offs = np.unique(off)
    if offs.size != 3 or (offs <= 0).any():
        raise SystemExit(f"not a three-family forward stencil: offsets {offs}")
    masks = np.zeros((3, n), dtype=np.uint8)
    consts = np.zeros((3, 7))
    for k, o in enumerate(offs):
        sel = off == o
        rows = np.column_stack([table[sel], X[links[sel, 1]] - X[links[sel, 0]]])
        if np.ptp(rows, axis=0).max() > 1e-12 * np.abs(rows).max():
            raise SystemExit(f"family {o}: table rows / X_ij differ (not a uniform block)")
        consts[k] = rows[0]
        masks[k, links[sel, 0]] = 1
    return offs.astype(np.int64), masks, consts


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--links", type=float, default=1e6)
    ap.add_argument("--repeat", type=int, default=9)
    opt = ap.parse_args()
    print(f"load average before: {os.getloadavg()}")
    sim = bench_simulation(int(opt.links))
    a = sim.arrays
    loop, names = sim.link_loop()
    largs = [a[k] for k in names]
    inner = getattr(sim.module, f"_{loop.__name__}")
    lsched = link_schedule(a["links"])
    x, X, links, table, f = a["x"], a["X"], a["links"], a["link_law.table"], a["f"]
    n, nl = x.shape[0], links.shape[0]
    offs, masks, consts = families(links, X, table)
    tx, ty = np.zeros((3, BLOCK)), np.zeros((3, BLOCK))
    xs = np.zeros((2, BLOCK + int(offs[2])))
    print(f"offsets {offs.tolist()}, links per family {masks.sum(axis=1).astype(int).tolist()}")
    f[:] = 0.0
    e_ref = inner(*largs, lsched)
    f_ref = f.copy()
    f[:] = 0.0
    e_st = stencil_forces(x, f, offs, masks, consts, tx, ty, xs)
    # the engine's X[j] - X[i] carries the round-off of the positions, eps max|X|, which the
    # stencil's one X_ij per family does not: forces differ on the scale k_s eps max|X|
    tol = 8.0 * np.finfo(float).eps * float(np.abs(X).max()) * float(table[:, :2].max())
    err = np.abs(f - f_ref).max()
    print(f"  stencil: forces within {err / tol:.2f} x (8 eps max|X| k) of engine, energy "
          f"{abs(e_st - e_ref) / abs(e_ref):.1e} relative")
    assert err < tol and abs(e_st - e_ref) < 1e-11 * abs(e_ref)
    variants = {"engine": lambda: inner(*largs, lsched),
                "stencil": lambda: stencil_forces(x, f, offs, masks, consts, tx, ty, xs)}
    big = 1 << 23
    ta, tb, tc = np.zeros(big), np.random.default_rng(0).random(big), np.ones(big)
    times = dict.fromkeys(variants, math.inf)
    triad = math.inf
    for _ in range(opt.repeat):  # interleaved
        for name, fn in variants.items():
            times[name] = min(times[name], best_seconds(fn, 1))
        triad = min(triad, best_seconds(lambda: _triad(ta, tb, tc, 3.0), 1))
    bw = 24.0 * big / triad
    print(f"elastic block: {n} elements, {nl} links; STREAM triad {bw / 1e9:.3g} GB/s "
          f"(best of {opt.repeat})")
    for name, t in times.items():
        rate = nl / t
        moved = BYTES_PER_LINK if name == "engine" else STENCIL_BYTES_PER_LINK
        print(f"  {name:8s} {1e9 * t / nl:6.2f} ns/link = {rate:.3g} link-updates/s: "
              f"{100 * rate * moved / bw:5.1f} % of the triad bound at the {moved:.0f} B per "
              f"link it moves; {100 * rate * BYTES_PER_LINK / bw:5.1f} % by the engine's "
              f"{BYTES_PER_LINK:.0f} B")
    print(f"  engine / stencil time: {times['engine'] / times['stencil']:.2f}")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
