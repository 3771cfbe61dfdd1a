"""Are the two CPUs equally fast for the step? The host bound of a static 2-thread split (issue 12).

The parallel step gives each thread an equal, fixed share of every phase (``prange`` halves,
link and row chunks by colour), which keeps the results bit-identical at any thread count. Such
a split is as slow as its slower thread: with the serial step taking t_a seconds on CPU a and
t_b on CPU b, the 2-thread step takes at least max(t_a, t_b) / 2, and its speed-up against the
faster CPU's serial step is at most 2 min(t_a, t_b) / max(t_a, t_b) (the *host bound*; 2 on two
equal cores, less when one CPU shares its core with another tenant's work).

This script times, interleaved in one process so that a change of the host's load hits every
configuration alike: the serial step module pinned to each CPU in turn (the calling thread's
affinity), the parallel module at 2 threads (unpinned, as the engine runs it), and an
L1-resident compute probe pinned to each CPU. Each figure is the minimum and the median of
``--repeat`` samples of ``--steps`` steps of the Taylor bar of examples/taylor_bar.toml at
``--across`` columns, 3 us into the impact.

    NUMBA_NUM_THREADS=2 python benchmarks/bench_cpu_asymmetry.py [--across 24] [--repeat 40]
"""

from __future__ import annotations

import argparse
import os
import time

import numba
import numpy as np

from impactdem.bench import plastic_taylor
from impactdem.engine import codegen


@numba.njit(cache=True)
def _probe(a, reps):
    """Square roots and divisions on an L1-resident array: the CPU alone, no memory."""
    s = 0.0
    for r in range(reps):
        for i in range(a.shape[0]):
            s += np.sqrt(a[i] + r) / (a[i] + 1.0)
    return s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--across", type=int, default=24)
    ap.add_argument("--repeat", type=int, default=40)
    ap.add_argument("--steps", type=int, default=10)
    opt = ap.parse_args()
    cpus = sorted(os.sched_getaffinity(0))
    if len(cpus) < 2 or numba.config.NUMBA_NUM_THREADS < 2:
        raise SystemExit("needs two CPUs and NUMBA_NUM_THREADS >= 2")
    cpus = cpus[:2]
    print(f"load average before: {os.getloadavg()}")
    sim = plastic_taylor(opt.across)
    a, n = sim.arrays, sim.lattice.n_elements
    snapshot = {k: a[k].copy() for k in sim.state_names}
    dim = a["x"].shape[1]
    serial = codegen.build(sim.kernels, sim.arg_names, dim=dim, parallel=False)
    parallel = codegen.build(sim.kernels, sim.arg_names, dim=dim, parallel=True)
    probe_data = np.random.default_rng(0).random(2048)
    _probe(probe_data, 1)

    def step(module, threads):
        numba.set_num_threads(threads)
        for k, v in snapshot.items():
            a[k][...] = v
        args = sim.args()
        module.run(2, sim.time, sim.dt, *args)
        t0 = time.perf_counter()
        module.run(opt.steps, sim.time, sim.dt, *args)
        return (time.perf_counter() - t0) / (opt.steps * n)

    def probe():
        t0 = time.perf_counter()
        _probe(probe_data, 200)
        return (time.perf_counter() - t0) / (200 * probe_data.size)

    configs = {f"serial step on CPU {c}": (c, lambda: step(serial, 1)) for c in cpus}
    configs["parallel step, 2 threads"] = (None, lambda: step(parallel, 2))
    configs.update({f"compute probe on CPU {c}": (c, probe) for c in cpus})
    samples = {name: [] for name in configs}
    for _ in range(opt.repeat):
        for name, (cpu, fn) in configs.items():
            os.sched_setaffinity(0, {cpu} if cpu is not None else set(cpus))
            samples[name].append(fn())
    os.sched_setaffinity(0, set(cpus))
    stat = {name: (min(s), float(np.median(s))) for name, s in samples.items()}
    print(f"Taylor bar K = {opt.across}: {n} elements; {opt.repeat} interleaved samples of "
          f"{opt.steps} steps")
    for name, (lo, med) in stat.items():
        print(f"  {name:28s} min {1e9 * lo:7.2f}  median {1e9 * med:7.2f} ns per "
              f"{'element-step' if 'step' in name else 'iteration'}")
    for k, label in ((0, "min"), (1, "median")):
        ta, tb = (stat[f"serial step on CPU {c}"][k] for c in cpus)
        fast, slow = min(ta, tb), max(ta, tb)
        p2 = stat["parallel step, 2 threads"][k]
        print(f"  by the {label}s: CPU speeds {fast / slow:.2f} of each other; host bound of a "
              f"static split 2 x {fast / slow:.2f} = {2 * fast / slow:.2f}; measured 2-thread "
              f"speed-up against the faster CPU's serial step {fast / p2:.2f}, against the "
              f"slower's {slow / p2:.2f}")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
