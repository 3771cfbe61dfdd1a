"""Mode H on two threads (issue 12, session 17): the parallel stress scatter against the step of
session 16 (serial scatter inside the parallel step), phase by phase, in one process.

Modules (one scene, one set of arrays, the state restored before every sample):
- ``serial``: the serial step module (what ``--threads 1`` runs);
- ``parallel``: the parallel step module as the engine renders it (Mode H's stress fold-in and
  scatter in the race-free row colours, ``mls_stress.element_stress_forces_parallel``);
- ``kicks apart``: the parallel module with the kicks and the drift in separate loops
  (``codegen.render(fuse=False)``: three parallel regions per step for them instead of one);
- ``s16``: that module with Mode H's import line swapped back to the serial
  ``element_stress_forces``: the parallel step of session 16.

Each configuration (module, threads) runs ``--steps`` steps from the same plastic state (the
Taylor bar of examples/taylor_bar.toml at ``--across`` columns, 3 us into the impact); the figure
is the minimum wall time of ``--repeat`` samples, the configurations interleaved within a round.
Then every phase of the parallel step (the kernels the module imports, the link loop with its
schedule, and the rest: kicks, drift, constraint, kinetic energy) is timed alone at 1 and 2
threads, which gives the serial fraction of the step and the Amdahl limit from the phases' own
speed-ups. The load average is printed before and after.

    NUMBA_NUM_THREADS=2 python benchmarks/bench_threads_s17.py [--across 24] [--repeat 7]
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time

import numba
import numpy as np

from impactdem.bench import import_source, plastic_taylor
from impactdem.engine import codegen
from impactdem.engine.schedule import link_schedule
from impactdem.interfaces import resolve

NEW = "element_stress_forces_parallel as k"


@numba.njit(parallel=True, cache=True)
def _region(out):
    """One parallel region with next to no work: its start and barrier cost."""
    for i in numba.prange(out.shape[0]):
        out[i] += 1.0
OLD = "element_stress_forces as k"


def _samples(fn, restore, repeat: int) -> float:
    """Best wall seconds of ``fn()`` over ``repeat`` samples, the state restored before each."""
    best = math.inf
    for _ in range(repeat):
        restore()
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--across", type=int, default=24)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--steps", type=int, default=40)
    opt = ap.parse_args()
    if numba.config.NUMBA_NUM_THREADS < 2:
        raise SystemExit("run with NUMBA_NUM_THREADS=2 (or unset) to compare 1 and 2 threads")
    print(f"load average before: {os.getloadavg()}")
    sim = plastic_taylor(opt.across)
    a, n = sim.arrays, sim.lattice.n_elements
    snapshot = {k: v.copy() for k, v in a.items() if isinstance(v, np.ndarray)}

    def restore():
        for k, v in snapshot.items():
            a[k][...] = v

    dim = a["x"].shape[1]
    serial = codegen.build(sim.kernels, sim.arg_names, dim=dim, parallel=False)
    par = codegen.build(sim.kernels, sim.arg_names, dim=dim, parallel=True)
    apart = codegen.render(sim.kernels, sim.arg_names, dim=dim, parallel=True, fuse=False)
    if NEW not in apart:
        raise SystemExit(f"the parallel step has no line {NEW!r}")
    with tempfile.TemporaryDirectory() as tmp:
        s16 = import_source(apart.replace(NEW, OLD), tmp, "impactdem_step_s17_s16")
        mods = {"serial": serial, "parallel": par, "s16": s16,
                "kicks apart": import_source(apart, tmp, "impactdem_step_s17_apart")}
        configs = [("serial", 1), ("parallel", 1), ("parallel", 2), ("s16", 1), ("s16", 2),
                   ("kicks apart", 2)]
        args = sim.args()

        def step(name, threads, steps):
            numba.set_num_threads(threads)
            mods[name].run(steps, sim.time, sim.dt, *args)

        x_end = {}
        for c in configs:  # compile, warm, and the results after --steps steps
            restore()
            step(*c, opt.steps)
            x_end[c] = a["x"].copy()
        same = np.array_equal(x_end[("parallel", 1)], x_end[("parallel", 2)])
        print(f"x after {opt.steps} steps: parallel at 1 and 2 threads bit-identical: {same}; "
              f"parallel against serial "
              f"{np.abs(x_end[('parallel', 2)] - x_end[('serial', 1)]).max():.2e} m, s16 "
              f"against serial {np.abs(x_end[('s16', 2)] - x_end[('serial', 1)]).max():.2e} m")
        best = dict.fromkeys(configs, math.inf)
        for _ in range(opt.repeat):
            for c in configs:
                best[c] = min(best[c], _samples(lambda c=c: step(*c, opt.steps), restore, 1))
        print(f"Taylor bar K = {opt.across} ({n} rings), {opt.steps} steps, min of "
              f"{opt.repeat} (wall time):")
        for c, t in best.items():
            print(f"  {c[0]:11s} {c[1]} thread(s): {1e9 * t / opt.steps / n:6.1f} ns per "
                  f"element-step = {n * opt.steps / t:.3g} element-steps/s")
        s1 = best[("serial", 1)]
        print(f"  2-thread speed-up against the serial module: parallel "
              f"{s1 / best[('parallel', 2)]:.2f}, s16 {s1 / best[('s16', 2)]:.2f}; against the "
              f"same module at 1 thread: {best[('parallel', 1)] / best[('parallel', 2)]:.2f}, "
              f"{best[('s16', 1)] / best[('s16', 2)]:.2f}; parallel with the kicks apart "
              f"{s1 / best[('kicks apart', 2)]:.2f} against the serial module")
        phases(sim, par, s16, restore, opt.repeat * 5, best, opt.steps)
    print(f"load average after: {os.getloadavg()}")


def phases(sim, par, s16, restore, repeat: int, best, steps: int) -> None:
    """Every phase of the parallel step alone at 1 and 2 threads (ns per element)."""
    a, n = sim.arrays, sim.lattice.n_elements
    rows = []
    for k, (prefix, kern) in enumerate(sim.kernels):
        if kern.phase == "link":
            names = codegen.link_loop_params(prefix, kern, set(sim.arg_names))
            sched = link_schedule(a["links"])
            fns = [(f"{kern.name} (link loop)", getattr(par, f"_link_loop{k}"),
                    [a[m] for m in names] + [sched])]
        else:
            kargs = [a[resolve(prefix, m)] if m not in codegen.SCALARS else 0.0
                     for m in kern.args]
            fns = [(codegen._variant(kern, True), getattr(par, f"k{k}"), kargs)]
            if getattr(s16, f"k{k}") is not getattr(par, f"k{k}"):
                fns.append((f"{kern.name} (s16)", getattr(s16, f"k{k}"), kargs))
        for name, fn, fargs in fns:
            t = []
            for threads in (1, 2):
                numba.set_num_threads(threads)
                t.append(_samples(lambda fn=fn, fargs=fargs: fn(*fargs), restore, repeat))
            rows.append((name, *t))
    whole = [best[("parallel", 1)] / steps, best[("parallel", 2)] / steps]
    own = [[t[i] for name, *t in rows if "(s16)" not in name] for i in (0, 1)]
    rest = [whole[i] - sum(own[i]) for i in (0, 1)]
    rows.append(("rest: kicks, drift, constraint, kinetic energy, calls", *rest))
    print(f"phases of the parallel step alone, ns per element (1 thread, 2 threads, ratio); "
          f"whole step {1e9 * whole[0] / n:.1f} / {1e9 * whole[1] / n:.1f}:")
    for name, t1, t2 in rows:
        print(f"  {name:58s} {1e9 * t1 / n:6.1f} {1e9 * t2 / n:6.1f}  {t1 / t2:5.2f}")
    kern = [(t1, t2) for name, t1, t2 in rows[:-1] if "(s16)" not in name]
    print(f"  the kernels alone: {1e9 * sum(t for t, _ in kern) / n:.1f} ns at 1 thread, "
          f"{1e9 * sum(t for _, t in kern) / n:.1f} at 2: "
          f"{sum(t for t, _ in kern) / sum(t for _, t in kern):.2f}x")
    serial = sum(t1 for t1, t2 in kern if t1 / t2 < 1.15)
    rows, links = a["strain.rows"], link_schedule(a["links"])
    regions = 3 + (links[2].size - 1) + int(rows[1])  # kicks+drift, gather, J2; colours
    out = np.zeros(2)
    numba.set_num_threads(2)
    t_region = _samples(lambda: _region(out), lambda: None, repeat * 20)
    print(f"  parallel regions per step: {regions} (link loop {links[2].size - 1} colours, "
          f"stress scatter {int(rows[1])}); an empty region at 2 threads {1e6 * t_region:.2f} "
          f"us: {100 * regions * t_region / whole[1]:.1f} % of the 2-thread step")
    frac = serial / whole[0]
    print(f"  kernels that do not scale (ratio < 1.15): {100 * frac:.1f} % of the 1-thread step; "
          f"Amdahl limit at 2 threads {1 / (frac + (1 - frac) / 2):.2f}")


if __name__ == "__main__":
    main()
