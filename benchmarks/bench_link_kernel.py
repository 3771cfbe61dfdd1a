"""Elastic link kernel against the triad bound (issue 12, target 3): layouts, measured in one run.

On the free elastic block of ``impactdem bench`` with ``--links`` links, the same link forces
are computed by:

- ``engine+schedule``: ``Simulation.link_loop()``, which computes the link schedule on every
  call (what ``impactdem bench`` timed before issue 12; the step computes it once per chunk of
  up to 200 steps);
- ``engine``: the engine-written loop around ``elastic_link`` with the schedule computed once
  (what the step runs today): one pass in the chunks of the link schedule, scalar scatter into
  f[i], f[j], int64 link indices, X gathered for the tangential term;
- ``one-chunk``: the same generated loop given a one-chunk schedule (the links in memory
  order, as a serial step module could run them);
- ``chunked``: the engine's loop re-written here (same chunk and colour order) with fastmath
  (the engine compiles the elastic body without: its Kernel does not ask for it);
- ``plain``: the same body in a plain loop over the links (no chunk schedule);
  ``plain-numpy-em``: that loop compiled with ``error_model="numpy"`` (no zero-division check
  per division); ``plain-numpy-i32``: and int32 link indices;
- ``one-pass-i32``: the same loop with int32 link indices and the reference term X_ij . s0
  precomputed per link (no X gather): 8 + 48 B streamed per link instead of 16 + 40 B + X;
- ``two-pass``: the link forces into a per-link array in a pass without scatter, then a
  per-element gather of the incident link forces through a CSR (element -> links, with the
  sign), int32 throughout (LLVM still does not vectorise the first pass: it gathers x);
- ``three-pass``: x_j - x_i into contiguous arrays, the link law on contiguous arrays only
  (vectorised: vsqrtpd/vdivpd, which needs ``error_model="numpy"``), then the CSR gather.

Every variant is checked against ``engine`` (forces to 1e-13 of k_n L0, the round-off scale of a
link force, energy to 1e-12 relative: the sums run in another order) and timed interleaved with
a STREAM triad (one thread); each figure is the best of ``--repeat``. The fraction of the bound
is rate x ``impactdem.bench.BYTES_PER_LINK`` / triad bandwidth, as in ``impactdem bench`` (the
minimal traffic of one link update).

    NUMBA_NUM_THREADS=1 python benchmarks/bench_link_kernel.py [--links 1e6] [--repeat 7]
"""

from __future__ import annotations

import argparse
import functools
import math
import os

import numpy as np
from numba import njit

from impactdem.bench import BYTES_PER_LINK, _triad, bench_simulation, best_seconds
from impactdem.engine.schedule import link_schedule
from impactdem.models.links.elastic import elastic_link

FM = {"nsz", "arcp", "contract", "reassoc"}


def _plain_loop(x, X, f, links, table):
    """The engine's loop without the chunk schedule, around the same body (``elastic_link``)."""
    e = 0.0
    for l in range(links.shape[0]):
        i = links[l, 0]
        j = links[l, 1]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        d = math.sqrt(dx * dx + dy * dy)
        fx, fy, el = elastic_link(l, i, j, dx, dy, d, table)
        f[i, 0] += fx
        f[j, 0] -= fx
        f[i, 1] += fy
        f[j, 1] -= fy
        e += el
    return e


def _chunked_loop(x, X, f, links, table, lsched):
    """The plain loop's body in the engine's chunk and colour order (``schedule.link_schedule``),
    written here the way engine/codegen.py writes it."""
    start, order, cptr, echunk = lsched
    for col in range(cptr.shape[0] - 1):
        for q in range(cptr[col], cptr[col + 1]):
            c = order[q]
            ec = 0.0
            for l in range(start[c], start[c + 1]):
                i = links[l, 0]
                j = links[l, 1]
                dx = x[j, 0] - x[i, 0]
                dy = x[j, 1] - x[i, 1]
                d = math.sqrt(dx * dx + dy * dy)
                fx, fy, el = elastic_link(l, i, j, dx, dy, d, table)
                f[i, 0] += fx
                f[j, 0] -= fx
                f[i, 1] += fy
                f[j, 1] -= fy
                ec += el
            echunk[c] = ec
    e = 0.0
    for c in range(echunk.shape[0]):
        e += echunk[c]
    return e


chunked = njit(cache=True, fastmath=FM)(_chunked_loop)
#: numba's default error model checks every division for zero (and raises ZeroDivisionError):
#: the branch keeps LLVM from vectorising; error_model="numpy" gives inf/nan instead (which the
#: health check reports), the results are otherwise bit-identical
plain_python_em = njit(cache=True, fastmath=FM)(_plain_loop)
plain_numpy_em = njit(cache=True, fastmath=FM, error_model="numpy")(_plain_loop)


@njit(cache=True, fastmath=FM, error_model="numpy")
def one_pass_i32(x, f, links32, tab):
    """tab columns: k_n, k_s, L0, s0x, s0y, X_ij . s0. Returns the link energy [J]."""
    e = 0.0
    for l in range(links32.shape[0]):
        i = links32[l, 0]
        j = links32[l, 1]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        d = math.sqrt(dx * dx + dy * dy)
        kn = tab[l, 0]
        ks = tab[l, 1]
        dn = d - tab[l, 2]
        us = dx * tab[l, 3] + dy * tab[l, 4] - tab[l, 5]
        fn = kn * dn / d
        fs = ks * us
        fx = fn * dx + fs * tab[l, 3]
        fy = fn * dy + fs * tab[l, 4]
        f[i, 0] += fx
        f[j, 0] -= fx
        f[i, 1] += fy
        f[j, 1] -= fy
        e += 0.5 * (kn * dn * dn + ks * us * us)
    return e


@njit(cache=True, fastmath=FM, error_model="numpy")
def link_pass(x, li, lj, kn, ks, L0, s0x, s0y, c, fl):
    """Per-link forces on i into fl (2, n_links), no scatter (structure of arrays)."""
    e = 0.0
    for l in range(li.shape[0]):
        i = li[l]
        j = lj[l]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        d = math.sqrt(dx * dx + dy * dy)
        dn = d - L0[l]
        us = dx * s0x[l] + dy * s0y[l] - c[l]
        fn = kn[l] * dn / d
        fs = ks[l] * us
        fl[0, l] = fn * dx + fs * s0x[l]
        fl[1, l] = fn * dy + fs * s0y[l]
        e += 0.5 * (kn[l] * dn * dn + ks[l] * us * us)
    return e


@njit(cache=True, fastmath=FM, error_model="numpy")
def gather_pass(f, fl, eptr, elink, esign):
    """f[i] += sum over the links of i of +-fl (sign +1 where i is the first end)."""
    for i in range(f.shape[0]):
        sx = 0.0
        sy = 0.0
        for k in range(eptr[i], eptr[i + 1]):
            l = elink[k]
            s = esign[k]
            sx += s * fl[0, l]
            sy += s * fl[1, l]
        f[i, 0] += sx
        f[i, 1] += sy


@njit(cache=True, fastmath=FM, error_model="numpy")
def link_vectors(x, li, lj, dx, dy):
    """x_j - x_i of every link into contiguous arrays (the only gather of the three-pass)."""
    for l in range(li.shape[0]):
        i = li[l]
        j = lj[l]
        dx[l] = x[j, 0] - x[i, 0]
        dy[l] = x[j, 1] - x[i, 1]


@njit(cache=True, fastmath=FM, error_model="numpy")
def link_forces_contiguous(dx, dy, kn, ks, L0, s0x, s0y, c, fx, fy):
    """The link law on contiguous 1D arrays only: LLVM vectorises it (vsqrtpd, vdivpd)."""
    e = 0.0
    for l in range(dx.shape[0]):
        d = math.sqrt(dx[l] * dx[l] + dy[l] * dy[l])
        dn = d - L0[l]
        us = dx[l] * s0x[l] + dy[l] * s0y[l] - c[l]
        fn = kn[l] * dn / d
        fs = ks[l] * us
        fx[l] = fn * dx[l] + fs * s0x[l]
        fy[l] = fn * dy[l] + fs * s0y[l]
        e += 0.5 * (kn[l] * dn * dn + ks[l] * us * us)
    return e


@njit(cache=True, fastmath=FM, error_model="numpy")
def gather_pass_xy(f, fx, fy, eptr, elink, esign):
    """f[i] += sum over the links of i of +-(fx, fy)."""
    for i in range(f.shape[0]):
        sx = 0.0
        sy = 0.0
        for k in range(eptr[i], eptr[i + 1]):
            l = elink[k]
            s = esign[k]
            sx += s * fx[l]
            sy += s * fy[l]
        f[i, 0] += sx
        f[i, 1] += sy


@njit(cache=True)
def three_pass(x, f, li, lj, kn, ks, L0, s0x, s0y, c, dx, dy, fx, fy, eptr, elink, esign):
    link_vectors(x, li, lj, dx, dy)
    e = link_forces_contiguous(dx, dy, kn, ks, L0, s0x, s0y, c, fx, fy)
    gather_pass_xy(f, fx, fy, eptr, elink, esign)
    return e


@njit(cache=True)
def two_pass(x, f, li, lj, kn, ks, L0, s0x, s0y, c, fl, eptr, elink, esign):
    e = link_pass(x, li, lj, kn, ks, L0, s0x, s0y, c, fl)
    gather_pass(f, fl, eptr, elink, esign)
    return e


def element_links(n: int, links: np.ndarray):
    """CSR element -> incident links (int32) with the sign of the force on the element."""
    nl = links.shape[0]
    ends = np.concatenate([links[:, 0], links[:, 1]])
    lid = np.concatenate([np.arange(nl), np.arange(nl)])
    sgn = np.concatenate([np.ones(nl), -np.ones(nl)])
    order = np.lexsort((lid, ends))
    eptr = np.zeros(n + 1, dtype=np.int32)
    np.cumsum(np.bincount(ends, minlength=n), out=eptr[1:])
    return eptr, lid[order].astype(np.int32), sgn[order]


best = functools.partial(best_seconds, min_time=0.1)  # [s] per sample


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--links", type=float, default=1e6)
    ap.add_argument("--repeat", type=int, default=7)
    opt = ap.parse_args()
    print(f"load average before: {os.getloadavg()}")
    sim = bench_simulation(int(opt.links))
    a = sim.arrays
    loop, names = sim.link_loop()
    largs = [a[k] for k in names]
    x, X, links, table = a["x"], a["X"], a["links"], a["link_law.table"]
    n, nl = x.shape[0], links.shape[0]
    Xij = X[links[:, 1]] - X[links[:, 0]]
    c = Xij[:, 0] * table[:, 3] + Xij[:, 1] * table[:, 4]
    tab6 = np.ascontiguousarray(np.column_stack([table, c]))
    links32 = links.astype(np.int32)
    li, lj = np.ascontiguousarray(links32[:, 0]), np.ascontiguousarray(links32[:, 1])
    cols = [np.ascontiguousarray(table[:, k]) for k in range(5)]
    fl = np.zeros((2, nl))
    lsched = link_schedule(links)
    # the same layout as link_schedule with one chunk: the links in memory order
    one_chunk = (np.array([0, nl]), np.zeros(1, dtype=np.int64), np.array([0, 1]), np.zeros(1))
    work = [np.zeros(nl) for _ in range(4)]  # dx, dy, fx, fy
    eptr, elink, esign = element_links(n, links)
    f = a["f"]
    inner = getattr(sim.module, f"_{loop.__name__}")  # the loop taking the schedule
    variants = {
        "engine": lambda: inner(*largs, lsched),
        "engine+schedule": lambda: loop(*largs),
        "one-chunk": lambda: inner(*largs, one_chunk),
        "chunked": lambda: chunked(x, X, f, links, table, lsched),
        "plain": lambda: plain_python_em(x, X, f, links, table),
        "plain-numpy-em": lambda: plain_numpy_em(x, X, f, links, table),
        "plain-numpy-i32": lambda: plain_numpy_em(x, X, f, links32, table),
        "one-pass-i32": lambda: one_pass_i32(x, f, links32, tab6),
        "two-pass": lambda: two_pass(x, f, li, lj, *cols, c, fl, eptr, elink, esign),
        "three-pass": lambda: three_pass(x, f, li, lj, *cols, c, *work, eptr, elink, esign),
    }
    # the variants add the same link forces in other orders and round |x_ij| - L0 differently
    # (FMA contraction): the round-off scale of a link force is eps k_n L0, not the force itself
    # (the strains are 1e-4), so compare on the scale k_n L0 (the force at unit strain)
    scale = float(np.max(table[:, 0] * table[:, 2]))
    ref = None
    for name, fn in variants.items():
        f[:] = 0.0
        e = fn()
        if ref is None:
            ref = (f.copy(), e)
        else:
            err = np.abs(f - ref[0]).max() / scale
            print(f"  {name}: forces within {err:.1e} k_n L0 of engine, energy "
                  f"{abs(e - ref[1]) / abs(ref[1]):.1e} relative")
            assert err < 1e-13 and abs(e - ref[1]) < 1e-12 * abs(ref[1])
    big = 1 << 23
    ta, tb, tc = np.zeros(big), np.random.default_rng(0).random(big), np.ones(big)
    times = dict.fromkeys(variants, math.inf)
    triad = math.inf
    for _ in range(opt.repeat):  # interleaved: a burst of load hits every variant
        for name, fn in variants.items():
            times[name] = min(times[name], best(fn, 1))
        triad = min(triad, best(lambda: _triad(ta, tb, tc, 3.0), 1))
    bw = 24.0 * big / triad
    print(f"elastic block: {n} elements, {nl} links; STREAM triad {bw / 1e9:.3g} GB/s "
          f"(best of {opt.repeat}); bound = {BYTES_PER_LINK:.0f} B per link update")
    for name, t in times.items():
        rate = nl / t
        print(f"  {name:14s} {1e9 * t / nl:6.2f} ns/link = {rate:.3g} link-updates/s = "
              f"{100 * rate * BYTES_PER_LINK / bw:5.1f} % of the triad bound")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
