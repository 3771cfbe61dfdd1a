"""Where the step time goes (issue 12): the dt recalibration's share of a run, the Mode H kernels
one by one, and the cost growth of the elastic step from 1e3 to 1e6 elements.

    NUMBA_NUM_THREADS=1 python benchmarks/bench_step_cost.py [--share 16] [--kernels 24]
        [--growth] [--repeat 3]

--share K: the full Taylor bar (examples/taylor_bar.toml at K columns), with the power iteration
of Simulation.calibrate_time_step timed by a wrapper: its count, time and share of the run.
--kernels K: the phases of the Mode H step on the same bar, 3 us into the impact, timed alone
(ns per element; best of --repeat), beside the whole step.
--growth: the free elastic block of ``impactdem bench`` at ~3e3, 3e4, 3e5 and 3e6 links (1e3 to
1e6 elements): element-steps/s of the compiled step at the current thread count.
"""

from __future__ import annotations

import argparse
import os
import time
import tomllib
from pathlib import Path

import numba

from impactdem.bench import bench_simulation, best_seconds
from impactdem.config import scene_from_dict
from impactdem.engine import Simulation
from impactdem.plugins import get_plugins

ROOT = Path(__file__).resolve().parents[1]


def taylor(across: int) -> Simulation:
    data = tomllib.loads((ROOT / "examples" / "taylor_bar.toml").read_text())
    data["lattice"]["elements_across"] = across
    return Simulation(scene_from_dict(data, get_plugins().registry))


best = best_seconds


def share(across: int) -> None:
    sim = taylor(across)
    spent = {"n": 0, "t": 0.0}
    original = sim.calibrate_time_step

    def timed(n_iter: int = 80) -> float:
        t0 = time.perf_counter()
        try:
            return original(n_iter)
        finally:
            spent["n"] += 1
            spent["t"] += time.perf_counter() - t0

    sim.calibrate_time_step = timed
    s = sim.run()
    wall = s["wall_time_s"]
    print(f"Taylor bar K = {across} ({sim.lattice.n_elements} rings), full run at "
          f"{numba.get_num_threads()} thread(s): {s['steps']} steps in {wall:.2f} s = "
          f"{s['element_steps_per_s']:.3g} element-steps/s; L_f {1e3 * s['length_m']:.4g} mm, "
          f"R_max {1e3 * s['max_radius_m']:.4g} mm")
    print(f"  dt recalibrations (power iteration, 30 iterations each): {spent['n']} taking "
          f"{spent['t']:.3f} s = {100 * spent['t'] / wall:.1f} % of the run")


def kernels(across: int, repeat: int) -> None:
    sim = taylor(across)
    sim.advance(max(1, round(3e-6 / sim.dt)), sim.dt)
    a, n = sim.arrays, sim.lattice.n_elements
    mod = sim.module
    args = sim.args()
    rows = []
    for k, (prefix, kern) in enumerate(sim.kernels):
        if kern.phase == "link":
            fn, names = sim.link_loop(prefix)
            kargs = [a[m] for m in names]
        else:
            fn = getattr(mod, f"k{k}")
            kargs = [a[m if not m.startswith("self.") else f"{prefix}.{m[5:]}"]
                     if m not in ("t", "dt") else (0.0 if m == "t" else 0.0) for m in kern.args]
        t = best(lambda fn=fn, kargs=kargs: fn(*kargs), repeat)
        rows.append((f"{prefix}: {kern.name} ({kern.phase})", t))
    steps = 20
    t_step = best(lambda: mod.run(steps, sim.time, sim.dt, *args), repeat) / steps
    print(f"Mode H kernels alone, Taylor bar K = {across} ({n} rings), "
          f"{numba.get_num_threads()} thread(s), ns per element:")
    for name, t in rows:
        print(f"  {name:60s} {1e9 * t / n:7.1f}")
    print(f"  {'sum of the kernels':60s} {1e9 * sum(t for _, t in rows) / n:7.1f}")
    print(f"  {'whole step (kicks, drift, constraint, forces)':60s} {1e9 * t_step / n:7.1f}"
          f"  = {n / t_step:.3g} element-steps/s")


def growth(repeat: int) -> None:
    print(f"elastic block, {numba.get_num_threads()} thread(s):")
    for n_links in (3_000, 30_000, 300_000, 3_000_000):
        sim = bench_simulation(n_links)
        n = sim.lattice.n_elements
        args = sim.args()
        steps = max(2, min(200, int(2e6 / n)))
        run = sim.module.run
        t = best(lambda s=sim, r=run, a=args, k=steps: r(k, 0.0, s.dt, *a), repeat) / steps
        print(f"  {n:9d} elements, {sim.arrays['links'].shape[0]:9d} links: {n / t:.3g} "
              f"element-steps/s ({1e9 * t / n:.3g} ns/element-step, {steps} steps per call)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--share", type=int, default=0, metavar="K")
    ap.add_argument("--kernels", type=int, default=0, metavar="K")
    ap.add_argument("--growth", action="store_true")
    ap.add_argument("--repeat", type=int, default=3)
    opt = ap.parse_args()
    print(f"load average before: {os.getloadavg()}")
    if opt.kernels:
        kernels(opt.kernels, opt.repeat)
    if opt.growth:
        growth(opt.repeat)
    if opt.share:
        share(opt.share)
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
