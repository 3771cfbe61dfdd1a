"""Ways to zero an array in numba, timed (issue 12, session 21): ``z.fill(0.0)`` against
``z[:] = 0.0`` and an explicit loop, serially and in a ``prange`` over fixed chunks (a slice
assignment per chunk against an explicit loop per chunk). The serial step module zeroed the link
law's accumulators with ``.fill``, 8-13x slower than ``z[:] = 0.0`` on the session's host; the
parallel virial stress zeroed its chunks with slice assignments, 15 us per call.

    NUMBA_NUM_THREADS=2 python benchmarks/bench_zeroing.py [--rows 5052 333250] [--repeat 300]
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np
from numba import njit, prange

CHUNKS = 64


@njit
def fill(z):
    z.fill(0.0)


@njit
def colon(z):
    z[:] = 0.0


@njit
def loop(z):
    f = z.reshape(z.shape[0], -1)
    for e in range(f.shape[0]):
        for k in range(f.shape[1]):
            f[e, k] = 0.0


@njit(parallel=True)
def chunk_slices(z):
    n = z.shape[0]
    for c in prange(CHUNKS):
        z[c * n // CHUNKS:(c + 1) * n // CHUNKS, :] = 0.0


@njit(parallel=True)
def chunk_loops(z):
    n = z.shape[0]
    for c in prange(CHUNKS):
        for i in range(c * n // CHUNKS, (c + 1) * n // CHUNKS):
            for k in range(z.shape[1]):
                z[i, k] = 0.0


def best(fn, z, repeat):
    fn(z)
    b = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn(z)
        b = min(b, time.perf_counter() - t0)
    return b


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rows", type=int, nargs="+", default=[5052, 333250])
    ap.add_argument("--repeat", type=int, default=300)
    opt = ap.parse_args()
    print(f"numba {numba.__version__}, best of {opt.repeat}")
    for n in opt.rows:
        z3, z2 = np.ones((n, 2, 2)), np.ones((n, 4))
        numba.set_num_threads(1)
        for name, fn in (("z.fill(0.0)", fill), ("z[:] = 0.0", colon), ("explicit loop", loop)):
            t = best(fn, z3, opt.repeat)
            print(f"  ({n}, 2, 2) serial {name:16s} {t * 1e6:9.2f} us  {t / n * 1e9:5.2f} ns/row")
        for threads in sorted({1, numba.config.NUMBA_NUM_THREADS}):
            numba.set_num_threads(threads)
            for name, fn in (("slice per chunk", chunk_slices), ("loop per chunk", chunk_loops)):
                t = best(fn, z2, opt.repeat)
                print(f"  ({n}, 4) prange {threads} thread(s) {name:16s} {t * 1e6:9.2f} us")


if __name__ == "__main__":
    main()
