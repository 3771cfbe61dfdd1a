"""Mode H step on one thread (issue 12, session 17): the step module as the engine renders it
against the same module with the kicks and the drift in separate loops (the step of session
16), interleaved in one process.

``fused``: a step's last half-kick, the next step's first half-kick and its drift (which also
zeroes the forces) in one pass over the elements (engine/codegen.py, ``render(fuse=True)``);
``separate``: three passes, as before. Both are the serial module of the Taylor bar of
examples/taylor_bar.toml at ``--across`` columns, stepped 3 us into the impact; each runs
``--steps`` steps from the same state, minimum of ``--repeat`` samples of CPU time
(``time.process_time``: on a shared machine the wall time also counts the waits for a core).
Positions and velocities after the timed steps are compared (they must be equal bit for bit).

    NUMBA_NUM_THREADS=1 python benchmarks/bench_mode_h_s17.py [--across 24] [--repeat 40]
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile

import numpy as np

from impactdem.bench import cpu_seconds_per_step, import_source, plastic_taylor
from impactdem.engine import codegen


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--across", type=int, default=24)
    ap.add_argument("--repeat", type=int, default=40)
    ap.add_argument("--steps", type=int, default=60)
    opt = ap.parse_args()
    print(f"load average before: {os.getloadavg()}")
    sim = plastic_taylor(opt.across)
    n = sim.lattice.n_elements
    args = sim.args()
    dim = sim.arrays["x"].shape[1]
    with tempfile.TemporaryDirectory() as tmp:
        mods = {}
        for name, fuse in (("fused", True), ("separate", False)):
            src = codegen.render(sim.kernels, sim.arg_names, dim=dim, parallel=False, fuse=fuse)
            mods[name] = import_source(src, tmp, f"impactdem_step_s17_{name}")
        ix, iv = sim.arg_names.index("x"), sim.arg_names.index("v")

        def fresh():
            return [a.copy() if isinstance(a, np.ndarray) else a for a in args]

        end = {}
        for name, mod in mods.items():
            a = fresh()
            mod.run(opt.steps, sim.time, sim.dt, *a)
            end[name] = (a[ix], a[iv])
        same = all(np.array_equal(end["fused"][k], end["separate"][k]) for k in (0, 1))
        print(f"  x, v after {opt.steps} steps, fused against separate: bit-identical {same}")
        best = dict.fromkeys(mods, math.inf)
        for _ in range(opt.repeat):
            for name, mod in mods.items():
                best[name] = min(best[name], cpu_seconds_per_step(mod, fresh(), sim.time,
                                                                  sim.dt, opt.steps))
    print(f"Taylor bar K = {opt.across} ({n} rings), serial module, min of {opt.repeat}:")
    for name, t in best.items():
        print(f"  {name:9s} {1e9 * t / n:6.1f} ns per element-step = {n / t:.3g} "
              f"element-steps/s ({t / best['separate']:.3f} of separate)")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
