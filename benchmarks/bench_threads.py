"""Threads and step cost (issue 12): 1 against 2 threads, measured side by side in one process.

For each scene the same arrays are stepped by the serial step module (what ``--threads 1``
runs) and by the parallel module at 1 and at 2 threads (``numba.set_num_threads``). Before every
timed sample the state is restored, so every configuration does the same work; each figure is
the minimum over ``--repeat`` rounds, the configurations interleaved within a round so that a
burst of load from other jobs hits all of them. The load average is printed before and after.

    NUMBA_NUM_THREADS=2 python benchmarks/bench_threads.py [--taylor 24] [--links 1e6]
        [--repeat 5] [--steps 40]

Scenes: the Taylor bar of examples/taylor_bar.toml (Mode H, J2 copper) at ``--taylor`` columns,
stepped from a plastic state (3 us after impact); the free elastic block of ``impactdem bench``
with ``--links`` links, whose link loop alone is also set against a STREAM triad at 1 and
2 threads (the bandwidth bound of the loop, ``impactdem.bench.BYTES_PER_LINK``).
"""

from __future__ import annotations

import argparse
import math
import os
import time
import tomllib
from pathlib import Path

import numba
import numpy as np
from numba import njit, prange

from impactdem.bench import BYTES_PER_LINK, _triad, bench_simulation
from impactdem.config import scene_from_dict
from impactdem.engine import Simulation, codegen
from impactdem.plugins import get_plugins

ROOT = Path(__file__).resolve().parents[1]


@njit(parallel=True, cache=True)
def _triad_parallel(a, b, c, s):
    for i in prange(a.shape[0]):
        a[i] = b[i] + s * c[i]


def triad(threads: int, repeat: int, n: int = 1 << 23) -> float:
    """Best STREAM triad bandwidth [B/s] (24 B per element) at ``threads``."""
    numba.set_num_threads(threads)
    a, b, c = np.zeros(n), np.random.default_rng(0).random(n), np.random.default_rng(1).random(n)
    fn = _triad if threads == 1 else _triad_parallel
    fn(a, b, c, 3.0)
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn(a, b, c, 3.0)
        best = min(best, time.perf_counter() - t0)
    return 24.0 * n / best


def taylor(across: int) -> Simulation:
    data = tomllib.loads((ROOT / "examples" / "taylor_bar.toml").read_text())
    data["lattice"]["elements_across"] = across
    return Simulation(scene_from_dict(data, get_plugins().registry))


class Stepper:
    """The serial and the parallel module on one Simulation's arrays, state restored per call."""

    def __init__(self, sim: Simulation):
        self.sim = sim
        self.serial = codegen.build(sim.kernels, sim.arg_names, dim=sim.arrays["x"].shape[1],
                                    parallel=False)
        self.parallel = codegen.build(sim.kernels, sim.arg_names, dim=sim.arrays["x"].shape[1],
                                      parallel=True)
        self.snapshot = {k: sim.arrays[k].copy() for k in sim.state_names}
        self.t0 = sim.time

    def restore(self) -> None:
        for k, v in self.snapshot.items():
            self.sim.arrays[k][...] = v

    def time(self, which: str, threads: int, steps: int) -> float:
        """Seconds per step."""
        numba.set_num_threads(threads)
        module = self.serial if which == "serial" else self.parallel
        self.restore()
        args = self.sim.args()
        t0 = time.perf_counter()
        module.run(steps, self.t0, self.sim.dt, *args)
        return (time.perf_counter() - t0) / steps


CONFIGS = (("serial", 1), ("parallel", 1), ("parallel", 2))


def compare(stepper: Stepper, steps: int, repeat: int) -> dict:
    for which, th in CONFIGS:  # compile / warm the caches
        stepper.time(which, th, 2)
    best = {c: math.inf for c in CONFIGS}
    for _ in range(repeat):
        for c in CONFIGS:
            best[c] = min(best[c], stepper.time(*c, steps))
    stepper.restore()
    return best


def report(name: str, n: int, best: dict) -> None:
    s1, p1, p2 = best[("serial", 1)], best[("parallel", 1)], best[("parallel", 2)]
    print(f"{name}: {n} elements")
    for (which, th), t in best.items():
        print(f"  {which:8s} {th} thread(s): {n / t:.3g} element-steps/s ({1e9 * t / n:.3g} "
              f"ns/element-step)")
    print(f"  2-thread speed-up: {s1 / p2:.2f} against the serial module, {p1 / p2:.2f} "
          f"against the parallel module at 1 thread; parallel module at 1 thread / serial: "
          f"{s1 / p1:.2f}")


def link_kernel(sim: Simulation, repeat: int) -> None:
    _, names = sim.link_loop()
    args = [sim.arrays[k] for k in names]
    k = [i for i, (p, kern) in enumerate(sim.kernels) if kern.phase == "link"][0]
    loop, ploop = (getattr(codegen.build(sim.kernels, sim.arg_names, parallel=p), f"link_loop{k}")
                   for p in (False, True))
    nl = sim.arrays["links"].shape[0]
    for threads, fn in ((1, loop), (1, ploop), (2, ploop)):
        numba.set_num_threads(threads)
        fn(*args)
        best = math.inf
        for _ in range(repeat):
            t0 = time.perf_counter()
            fn(*args)
            best = min(best, time.perf_counter() - t0)
        bw = triad(threads, repeat)
        rate = nl / best
        kind = "serial  " if fn is loop else "parallel"
        print(f"  link loop {kind} {threads} thread(s): {rate:.3g} link-updates/s "
              f"({1e9 * best / nl:.3g} ns/link); triad {bw / 1e9:.3g} GB/s at {threads} "
              f"thread(s): {100 * rate * BYTES_PER_LINK / bw:.0f} % of the bound "
              f"({BYTES_PER_LINK:.0f} B/link)")


def scatter(sim: Simulation, repeat: int) -> None:
    """Mode H's stress fold-in and scatter: the serial kernel against its parallel variant (the
    row colours of strain.rows, precomputed), and the plain scatter likewise."""
    from impactdem.engine.parallel_scatter import scatter_dEdF_scheduled
    from impactdem.models.links.mls_stress import (
        element_stress_forces,
        element_stress_forces_parallel,
    )
    from impactdem.models.links.scatter import scatter_dEdF

    a = sim.arrays
    ops = [a[k] for k in ("strain.ptr", "strain.idx", "strain.grad", "strain.sign")]
    mode_h = [a[k] for k in ("X", "f", "P", "volume")] + ops + [
        a[k].copy() for k in ("link_law.dEdF",)] + [a["link_law.params"], a["strain.rows"]]
    mode_h[1] = np.zeros_like(a["f"])
    T = a["link_law.dEdF"]
    f = np.zeros_like(a["f"])
    n = f.shape[0]
    for name, fn, args, threads in (
            ("serial scatter_dEdF", scatter_dEdF, (f, T, *ops), 1),
            ("scatter, row colours", scatter_dEdF_scheduled, (f, T, *ops, a["strain.rows"]), 1),
            ("scatter, row colours", scatter_dEdF_scheduled, (f, T, *ops, a["strain.rows"]), 2),
            ("element_stress_forces", element_stress_forces, mode_h, 1),
            ("  its parallel variant", element_stress_forces_parallel, mode_h, 1),
            ("  its parallel variant", element_stress_forces_parallel, mode_h, 2)):
        numba.set_num_threads(threads)
        fn(*args)
        best = math.inf
        for _ in range(repeat):
            t0 = time.perf_counter()
            for _ in range(20):
                fn(*args)
            best = min(best, (time.perf_counter() - t0) / 20)
        print(f"  {name:22s} {threads} thread(s): {1e9 * best / n:.3g} ns/element")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--taylor", type=int, default=24, help="Taylor bar columns (0: skip)")
    ap.add_argument("--links", type=float, default=1e6, help="elastic block links (0: skip)")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--steps", type=int, default=40, help="steps per timed sample")
    opt = ap.parse_args()
    if numba.config.NUMBA_NUM_THREADS < 2:
        raise SystemExit("run with NUMBA_NUM_THREADS=2 (or unset) to compare 1 and 2 threads")
    print(f"load average before: {os.getloadavg()}")
    if opt.taylor:
        sim = taylor(opt.taylor)
        sim.advance(max(1, round(3e-6 / sim.dt)), sim.dt)  # into the plastic impact
        report(f"Taylor bar K = {opt.taylor} (mls-stress, J2)", sim.lattice.n_elements,
               compare(Stepper(sim), opt.steps, opt.repeat))
        scatter(sim, opt.repeat)
    if opt.links:
        sim = bench_simulation(int(opt.links))
        n = sim.lattice.n_elements
        report(f"elastic block, {sim.arrays['links'].shape[0]} links", n,
               compare(Stepper(sim), max(2, opt.steps // 4), opt.repeat))
        link_kernel(sim, opt.repeat)
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
