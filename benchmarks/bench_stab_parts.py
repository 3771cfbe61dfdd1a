"""What the Mode H stabilisation link costs, part by part (Taylor bar, 3 us into the impact).

The engine's generated link loop (``_link_loop*`` of the step module) against the same loop
written here around bodies that drop one part each (not equivalent: timing only, CPU time by
time.process_time, minimum of ``--repeat``), and two equivalent bodies (checked bit for bit):

- ``same here``: the stabilisation law of session 18 (one function) in the loop written here
  (since session 19 the engine's loop is blockwise: it differs from these by round-off);
- ``cse``: the four dE/dF increments formed once for both elements;
- ``X from table``: X_ij stored per link (no X gather);
- ``no dEdF scatter``: the force part only (no dE/dF into the elements);
- ``no F, X, dEdF``: a central spring of the same shape (the elastic part of the loop).

    NUMBA_NUM_THREADS=1 python benchmarks/bench_stab_parts.py [--across 24] [--repeat 30]
"""

from __future__ import annotations

import argparse
import math
import os
import time
from pathlib import Path

import numpy as np
from numba import njit

from impactdem.bench import plastic_taylor
from impactdem.engine.schedule import link_schedule

ROOT = Path(__file__).resolve().parents[1]
FM = {"nsz", "arcp", "contract", "reassoc"}


@njit(inline="always")
def stabilisation_link(l, i, j, dx, dy, d, X, F, dEdF, table):
    """The law as one function, as the engine ran it until session 18 (since session 19 it is
    split into gather, body and scatter and runs blockwise: bench_link_passes.py --taylor)."""
    ul, ui, uj = np.uint64(l), np.uint64(i), np.uint64(j)
    X0 = X[uj, 0] - X[ui, 0]
    X1 = X[uj, 1] - X[ui, 1]
    y0 = 0.5 * ((F[ui, 0, 0] + F[uj, 0, 0]) * X0 + (F[ui, 0, 1] + F[uj, 0, 1]) * X1)
    y1 = 0.5 * ((F[ui, 1, 0] + F[uj, 1, 0]) * X0 + (F[ui, 1, 1] + F[uj, 1, 1]) * X1)
    ly = math.sqrt(y0 * y0 + y1 * y1)
    fl = table[ul, 0] * (d - ly)
    h = -0.5 * fl / ly
    dEdF[ui, 0, 0] += h * y0 * X0
    dEdF[ui, 0, 1] += h * y0 * X1
    dEdF[ui, 1, 0] += h * y1 * X0
    dEdF[ui, 1, 1] += h * y1 * X1
    dEdF[uj, 0, 0] += h * y0 * X0
    dEdF[uj, 0, 1] += h * y0 * X1
    dEdF[uj, 1, 0] += h * y1 * X0
    dEdF[uj, 1, 1] += h * y1 * X1
    return fl * dx / d, fl * dy / d, 0.5 * fl * (d - ly)


def make(body):
    @njit(fastmath=FM)
    def loop(x, f, links, X, F, dEdF, table, lsched):
        start, order, cptr, echunk = lsched
        dEdF.fill(0.0)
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
                    fx, fy, el = body(l, i, j, dx, dy, d, X, F, dEdF, table)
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
    return loop


@njit(inline="always")
def no_dedf(l, i, j, dx, dy, d, X, F, dEdF, table):
    X0 = X[j, 0] - X[i, 0]
    X1 = X[j, 1] - X[i, 1]
    y0 = 0.5 * ((F[i, 0, 0] + F[j, 0, 0]) * X0 + (F[i, 0, 1] + F[j, 0, 1]) * X1)
    y1 = 0.5 * ((F[i, 1, 0] + F[j, 1, 0]) * X0 + (F[i, 1, 1] + F[j, 1, 1]) * X1)
    ly = math.sqrt(y0 * y0 + y1 * y1)
    fl = table[l, 0] * (d - ly)
    return fl * dx / d, fl * dy / d, 0.5 * fl * (d - ly)


@njit(inline="always")
def spring_only(l, i, j, dx, dy, d, X, F, dEdF, table):
    fl = table[l, 0] * (d - 1e-4)
    return fl * dx / d, fl * dy / d, 0.5 * fl * (d - 1e-4)


@njit(inline="always")
def _increments(l, i, j, d, X0, X1, F, dEdF, table):
    y0 = 0.5 * ((F[i, 0, 0] + F[j, 0, 0]) * X0 + (F[i, 0, 1] + F[j, 0, 1]) * X1)
    y1 = 0.5 * ((F[i, 1, 0] + F[j, 1, 0]) * X0 + (F[i, 1, 1] + F[j, 1, 1]) * X1)
    ly = math.sqrt(y0 * y0 + y1 * y1)
    fl = table[l, 0] * (d - ly)
    h = -0.5 * fl / ly
    a = h * y0 * X0
    b = h * y0 * X1
    c = h * y1 * X0
    e = h * y1 * X1
    dEdF[i, 0, 0] += a
    dEdF[i, 0, 1] += b
    dEdF[i, 1, 0] += c
    dEdF[i, 1, 1] += e
    dEdF[j, 0, 0] += a
    dEdF[j, 0, 1] += b
    dEdF[j, 1, 0] += c
    dEdF[j, 1, 1] += e
    return fl, ly


@njit(inline="always")
def cse(l, i, j, dx, dy, d, X, F, dEdF, table):
    fl, ly = _increments(l, i, j, d, X[j, 0] - X[i, 0], X[j, 1] - X[i, 1], F, dEdF, table)
    return fl * dx / d, fl * dy / d, 0.5 * fl * (d - ly)


@njit(inline="always")
def x_table(l, i, j, dx, dy, d, X, F, dEdF, table):
    fl, ly = _increments(l, i, j, d, table[l, 1], table[l, 2], F, dEdF, table)
    return fl * dx / d, fl * dy / d, 0.5 * fl * (d - ly)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--across", type=int, default=24)
    ap.add_argument("--repeat", type=int, default=30)
    opt = ap.parse_args()
    print(f"load average before: {os.getloadavg()}")
    sim = plastic_taylor(opt.across)
    a = sim.arrays
    n = a["x"].shape[0]
    links = a["links"]
    loop = next(getattr(sim.module, k) for k in dir(sim.module) if k.startswith("_link_loop"))

    def engine(x, f, links, X, F, dEdF, table, lsched):  # the engine's loop takes no X
        return loop(x, f, links, F, dEdF, table, lsched)

    base = (a["x"], np.zeros((n, 2)), links, a["X"], a["F"], np.zeros((n, 2, 2)),
            a["link_law.table"], link_schedule(links))
    X = a["X"]
    tab3 = np.column_stack([a["link_law.table"][:, 0], X[links[:, 1]] - X[links[:, 0]]])
    variants = {"engine": (engine, None), "same here": (make(stabilisation_link), None),
                "cse": (make(cse), None), "X from table": (make(x_table), tab3),
                "no dEdF scatter": (make(no_dedf), None),
                "no F, X, dEdF": (make(spring_only), None)}

    def fresh(table):
        r = [v.copy() if isinstance(v, np.ndarray) else v for v in base]
        if table is not None:
            r[6] = table
        return r

    ref = fresh(None)
    engine(*ref)
    for name in ("same here", "cse", "X from table"):
        fn, table = variants[name]
        r = fresh(table)
        fn(*r)
        same = np.array_equal(r[1], ref[1]) and np.array_equal(r[5], ref[5])
        print(f"  {name}: forces and dE/dF {'bit-identical to' if same else 'DIFFER from'} "
              f"the engine's")
    best = dict.fromkeys(variants, math.inf)
    for _ in range(opt.repeat):
        for name, (fn, table) in variants.items():
            r = fresh(table)
            fn(*r)
            t0 = time.process_time()
            for _ in range(100):
                fn(*r)
            best[name] = min(best[name], (time.process_time() - t0) / 100)
    print(f"Taylor bar K = {opt.across} ({n} rings, {links.shape[0] / n:.2f} links per element), "
          f"min of {opt.repeat}, ns per element:")
    for name, t in best.items():
        print(f"  {name:16s} {1e9 * t / n:6.1f}")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
