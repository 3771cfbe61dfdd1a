"""A proposed change of the lead's engine/codegen.py measured on a throw-away copy of the step
module: the half-kick factor 0.5 dt / m_i computed once per call of ``run`` (dt and the masses
do not change within a call) instead of twice per element and step (two divisions per
element-step). The same numbers, so the positions must be bit-identical.

    NUMBA_NUM_THREADS=1 python benchmarks/bench_kick_s16.py [--across 24] [--repeat 30]
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
from pathlib import Path

import numpy as np

from impactdem.bench import cpu_seconds_per_step, import_source, plastic_taylor

ROOT = Path(__file__).resolve().parents[1]
KICK = "            a = 0.5 * dt / mass[i]\n"
START = "    taken = 0\n    nb = 0\n    moved = 0\n    for step in range(n_steps):\n"


def _hoisted(source: str, directory: Path):
    if source.count(KICK) != 2 or START not in source:
        raise SystemExit("the step module's run loop is not the expected one")
    src = source.replace(KICK, "            a = half_dt_m[i]\n")
    src = src.replace(START, "    half_dt_m = 0.5 * dt / mass\n" + START)
    return import_source(src, directory, "impactdem_step_kick_s16")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--across", type=int, default=24)
    ap.add_argument("--repeat", type=int, default=30)
    ap.add_argument("--steps", type=int, default=60)
    opt = ap.parse_args()
    print(f"load average before: {os.getloadavg()}")
    sim = plastic_taylor(opt.across)
    n = sim.lattice.n_elements
    with tempfile.TemporaryDirectory() as tmp:
        mods = {"as is": sim.module,
                "kick hoisted": _hoisted(Path(sim.module.SOURCE_PATH).read_text(), Path(tmp))}
        args = sim.args()
        ix, iv = sim.arg_names.index("x"), sim.arg_names.index("v")

        def fresh():
            return [a.copy() if isinstance(a, np.ndarray) else a for a in args]

        out = {}
        for name, mod in mods.items():
            a = fresh()
            mod.run(200, sim.time, sim.dt, *a)
            out[name] = (a[ix], a[iv])
        same = all(np.array_equal(p, q) for p, q in zip(out["as is"], out["kick hoisted"],
                                                         strict=True))
        print(f"  x, v after 200 steps: {'bit-identical' if same else 'DIFFER'}")
        best = dict.fromkeys(mods, math.inf)
        for _ in range(opt.repeat):
            for name, mod in mods.items():
                best[name] = min(best[name], cpu_seconds_per_step(mod, fresh(), sim.time,
                                                                  sim.dt, opt.steps))
    print(f"Taylor bar K = {opt.across} ({n} rings), CPU time, min of {opt.repeat}:")
    for name, t in best.items():
        print(f"  {name:13s} {1e9 * t / n:6.1f} ns per element-step = {n / t:.3g} "
              f"element-steps/s")
    print(f"  hoisted / as is: {best['kick hoisted'] / best['as is']:.3f}")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
