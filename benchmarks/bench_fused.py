"""Mode H step cost after fusion (issue 12): does one element pass for strain recovery + J2
stress update beat the two phases of the generated step?

The Taylor bar of examples/taylor_bar.toml at ``--across`` columns is stepped 3 us into the
impact (plastic). Its generated step module (``phases``: apply_gradient, then j2_hencky_stress)
is set beside a copy of the same module whose ``_forces`` / ``_internal_forces`` call
:func:`strain_stress_j2` below instead (``fused``: element i gathers F_i and updates its stress
while F_i is in registers). Both start from the same state; the script first checks that 200
steps give bit-identical arrays, then times ``--steps`` steps per sample, the two interleaved,
and prints the minimum over ``--repeat`` samples and the load average.

    NUMBA_NUM_THREADS=1 python benchmarks/bench_fused.py [--across 24] [--repeat 25]
        [--steps 60]

The fused kernel lives here and not in the engine because it did not pay (docs/performance.md,
"Step cost after fusion (issue 12)"): at K = 24 and K = 64 the two passes cost the same, the
step is bound by the arithmetic of the J2 update and the stabilisation links, not by passes
over the element arrays.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import tempfile
import time
from pathlib import Path

import numpy as np
from numba import njit

from impactdem.bench import import_source, plastic_taylor
from impactdem.models.plasticity import _FM, _scalar_element
from impactdem.models.strain.operator import gradient_row

ROOT = Path(__file__).resolve().parents[1]


@njit(fastmath=_FM)
def strain_stress_j2(x, X, F, ptr, idx, grad, sign, sparams, P, sigma, state, volume, energy,
                     mparams):
    """apply_gradient + the scalar J2 update in one pass (same row helpers; bit-identical to the
    phases before the J2 update was vectorised, models/j2_blocks.py: now it differs by
    round-off)."""
    axisymmetric = sparams[0] > 0.0
    K, mu, y0, H = mparams[0], mparams[1], mparams[2], mparams[3]
    e_total = 0.0
    wp = 0.0
    u = x - X  # the displacements apply_gradient forms (the same values)
    for i in range(x.shape[0]):
        gradient_row(u, x, X, F, ptr, idx, grad, sign, axisymmetric, i)
        e, w = _scalar_element(F, P, sigma, state, volume, i, K, mu, y0, H)
        e_total += e
        wp += w
    energy[4] += wp
    return e_total


def fused_module(source: str, directory: Path):
    """The step module with the strain and stress calls replaced by one fused call."""
    src = source.replace("from impactdem.engine.schedule import link_schedule",
                         "from impactdem.engine.schedule import link_schedule\n"
                         "from bench_fused import strain_stress_j2 as kf")
    m = re.search(r"    energy\[1\] \+= k0\((.*)\)\n    energy\[1\] \+= k1\((.*)\)\n", src)
    if m is None:
        raise SystemExit("the scene's step has no strain + stress phase pair to fuse")
    mat = m.group(2).split(", ")  # F, P, sigma, state, volume, energy, params
    args = ", ".join(m.group(1).split(", ") + mat[1:])
    src = src.replace(m.group(0), f"    energy[1] += kf({args})\n")
    m = re.search(r"    k0\((.*)\)\n    k1\((.*)\)\n", src)
    src = src.replace(m.group(0), f"    kf({args})\n")
    return import_source(src, directory, "impactdem_step_fused_bench")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--across", type=int, default=24)
    ap.add_argument("--repeat", type=int, default=25)
    ap.add_argument("--steps", type=int, default=60)
    opt = ap.parse_args()
    print(f"load average before: {os.getloadavg()}")
    sim = plastic_taylor(opt.across)
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    with tempfile.TemporaryDirectory() as tmp:
        mods = {"phases": sim.module,
                "fused": fused_module(Path(sim.module.SOURCE_PATH).read_text(), Path(tmp))}
        args = sim.args()

        def fresh():
            return [a.copy() if isinstance(a, np.ndarray) else a for a in args]

        out = {}
        for name, mod in mods.items():
            out[name] = fresh()
            mod.run(200, sim.time, sim.dt, *out[name])
        same = all(np.array_equal(a, b) for a, b in zip(out["phases"], out["fused"], strict=True)
                   if isinstance(a, np.ndarray))
        verdict = "bit-identical to" if same else "DIFFERS from"
        print(f"200 steps from the same state: fused {verdict} the phases")
        best = dict.fromkeys(mods, math.inf)
        for _ in range(opt.repeat):
            for name, mod in mods.items():
                a = fresh()
                mod.run(2, sim.time, sim.dt, *a)
                t0 = time.perf_counter()
                mod.run(opt.steps, sim.time, sim.dt, *a)
                best[name] = min(best[name], (time.perf_counter() - t0) / opt.steps)
    n = sim.lattice.n_elements
    print(f"Taylor bar K = {opt.across} ({n} rings), 1 process, min of {opt.repeat}:")
    for name, t in best.items():
        print(f"  {name:8s} {1e9 * t / n:6.1f} ns per element-step = {n / t:.3g} element-steps/s")
    print(f"  fused / phases time ratio {best['fused'] / best['phases']:.3f}")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
