"""Why the 1e6-link elastic block scales less on two threads on this host (issue 12, session 17).

Probes of the host, each at 1 and 2 threads in one process (best of ``--repeat``, wall time):
- ``compute``: independent square roots and divisions on an L1-resident array (no memory
  traffic): 2.0x on two threads when the two CPUs are two cores, about 1.0-1.3x when they are the
  two hardware threads of one core (the hypervisor does not say: lscpu reports 1 thread per core);
- ``triad``: STREAM triad on 3 x 64 MB (the memory bandwidth, 24 B per element);
- ``read``: a sum over 192 MB (read bandwidth alone);
- the elastic block of ``impactdem bench`` with ``--links`` links: its whole step (serial module
  at 1 thread, parallel module at 1 and 2, and the parallel module with the kicks and the drift
  in separate loops, ``codegen.render(fuse=False)``), and the link loop alone, in ns per link.

    NUMBA_NUM_THREADS=2 python benchmarks/bench_host_s17.py [--links 1e6] [--repeat 7]
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile

import numba
import numpy as np
from numba import njit, prange

from impactdem.bench import BYTES_PER_LINK, bench_simulation, best_seconds, import_source
from impactdem.engine import codegen


@njit(parallel=True, fastmath=True, cache=True)
def _compute(a, out, sweeps):
    """out[i] = sum over sweeps of sqrt(a[i] + s) / (a[i] + s + 1): throughput of the divider
    and the square root on an array that stays in L1 (each thread its own half)."""
    for i in prange(a.shape[0]):
        acc = 0.0
        v = a[i]
        for s in range(sweeps):
            w = v + s
            acc += math.sqrt(w) / (w + 1.0)
        out[i] = acc


@njit(parallel=True, cache=True)
def _triad(a, b, c, s):
    for i in prange(a.shape[0]):
        a[i] = b[i] + s * c[i]


@njit(parallel=True, fastmath=True, cache=True)  # fastmath: a vectorised sum, not an add chain
def _read(b):
    acc = 0.0
    for i in prange(b.shape[0]):
        acc += b[i]
    return acc


def best_of(fn, repeat: int) -> float:
    """Best seconds of one call of ``fn`` over ``repeat`` samples (after warm-up calls)."""
    return best_seconds(fn, repeat, min_time=0.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--links", type=float, default=1e6)
    ap.add_argument("--repeat", type=int, default=7)
    opt = ap.parse_args()
    if numba.config.NUMBA_NUM_THREADS < 2:
        raise SystemExit("run with NUMBA_NUM_THREADS=2 (or unset)")
    print(f"load average before: {os.getloadavg()}")
    small = np.random.default_rng(0).random(2048) + 1.0
    out = np.zeros_like(small)
    m = 1 << 23
    a, b, c = np.zeros(m), np.random.default_rng(1).random(m), np.random.default_rng(2).random(m)
    big = np.random.default_rng(3).random(3 * m)
    sim = bench_simulation(int(opt.links))
    nl, n = sim.arrays["links"].shape[0], sim.lattice.n_elements
    serial = codegen.build(sim.kernels, sim.arg_names, parallel=False)
    par = codegen.build(sim.kernels, sim.arg_names, parallel=True)
    tmp = tempfile.TemporaryDirectory()
    apart = import_source(codegen.render(sim.kernels, sim.arg_names, parallel=True, fuse=False),
                          tmp.name, "impactdem_step_s17_host_apart")
    args = sim.args()
    k = [i for i, (_, kern) in enumerate(sim.kernels) if kern.phase == "link"][0]
    _, names = sim.link_loop()
    largs = [sim.arrays[x] for x in names]
    steps = 4
    probes = {
        "compute (ns per element-sweep)": (lambda: _compute(small, out, 4000), small.size * 4000),
        "triad (GB/s)": (lambda: _triad(a, b, c, 3.0), None),
        "read (GB/s)": (lambda: _read(big), None),
        "link loop alone, parallel module (ns per link)":
            (lambda: getattr(par, f"link_loop{k}")(*largs), nl),
        "whole step, parallel module (ns per element-step)":
            (lambda: par.run(steps, 0.0, sim.dt, *args), n * steps),
        "whole step, kicks and drift apart (ns per element-step)":
            (lambda: apart.run(steps, 0.0, sim.dt, *args), n * steps),
    }
    res = {name: [math.inf, math.inf] for name in probes}
    for _ in range(opt.repeat):  # interleaved rounds
        for name, (fn, _count) in probes.items():
            for ti, threads in enumerate((1, 2)):
                numba.set_num_threads(threads)
                res[name][ti] = min(res[name][ti], best_of(fn, 1))
    numba.set_num_threads(1)
    t_serial = best_of(lambda: serial.run(steps, 0.0, sim.dt, *args), opt.repeat)
    t_sloop = best_of(lambda: getattr(serial, f"link_loop{k}")(*largs), opt.repeat)
    print(f"elastic block: {nl} links, {n} elements; {BYTES_PER_LINK:.0f} B per link")
    print(f"  {'probe':52s} {'1 thread':>10s} {'2 threads':>10s} {'ratio':>6s}")
    for name, (t1, t2) in res.items():
        count = probes[name][1]
        if name.startswith("triad"):
            v1, v2 = 24 * m / t1 / 1e9, 24 * m / t2 / 1e9
        elif name.startswith("read"):
            v1, v2 = 8 * 3 * m / t1 / 1e9, 8 * 3 * m / t2 / 1e9
        else:
            v1, v2 = 1e9 * t1 / count, 1e9 * t2 / count
        print(f"  {name:52s} {v1:10.3g} {v2:10.3g} {t1 / t2:6.2f}")
    print(f"  serial module at 1 thread: whole step {1e9 * t_serial / (n * steps):.3g} ns per "
          f"element-step, link loop {1e9 * t_sloop / nl:.3g} ns per link; 2-thread speed-up "
          f"of the step against it {t_serial / res[list(res)[-2]][1]:.2f} (kicks apart "
          f"{t_serial / res[list(res)[-1]][1]:.2f})")
    tmp.cleanup()
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
