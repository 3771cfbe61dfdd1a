"""Mode H step on the Taylor bar: the engine's step as it is against the same generated module
with this session's kernel changes undone one at a time, interleaved in one process.

Variants (the step module's import lines are swapped, nothing else):
- ``as is``: the vectorised J2 update (models/j2_blocks.py) and the strain gather over
  precomputed displacements (models/strain/operator.apply_gradient);
- ``scalar J2``: plasticity.j2_hencky_stress_scalar (libm log/exp, one element at a time);
- ``old gather``: LEGACY_apply_gradient below (verbatim copy of commit 2bc423d: reads x[j] and
  X[j] per stencil entry, no fastmath);
- ``before``: both undone (the step of commit 2bc423d).

The Taylor bar of examples/taylor_bar.toml at ``--across`` columns is stepped 3 us into the
impact; each variant then runs ``--steps`` steps from the same state, minimum of ``--repeat``
samples of CPU time (time.process_time: on a shared machine the wall time also counts the time
the process waits for a core), and the strain gather kernel alone, as is and legacy, likewise;
positions after 200 steps are compared with ``as is``. Load average printed.

    NUMBA_NUM_THREADS=1 python benchmarks/bench_mode_h_s16.py [--across 24] [--repeat 25]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from numba import njit, prange

from impactdem.bench import cpu_seconds_per_step, import_source, plastic_taylor
from impactdem.models.strain import operator

ROOT = Path(__file__).resolve().parents[1]
J2_NEW = "from impactdem.models.j2_blocks import j2_hencky_stress as k"
J2_OLD = "from impactdem.models.plasticity import j2_hencky_stress_scalar as k"
G_NEW = "from impactdem.models.strain.operator import apply_gradient as k"
G_OLD = "from bench_mode_h_s16 import LEGACY_apply_gradient as k"


@njit(cache=True)  # noqa: N802 (verbatim copy, commit 2bc423d)
def LEGACY_gradient_row(x, X, F, ptr, idx, grad, sign, axisymmetric, i):  # noqa: N802
    uix = x[i, 0] - X[i, 0]
    uiy = x[i, 1] - X[i, 1]
    g00 = 0.0
    g01 = 0.0
    g10 = 0.0
    g11 = 0.0
    for k in range(ptr[i], ptr[i + 1]):
        j = idx[k]
        dux = sign[k] * (x[j, 0] - X[j, 0]) - uix
        duy = x[j, 1] - X[j, 1] - uiy
        g00 += dux * grad[k, 0]
        g01 += dux * grad[k, 1]
        g10 += duy * grad[k, 0]
        g11 += duy * grad[k, 1]
    F[i, 0, 0] = 1.0 + g00
    F[i, 0, 1] = g01
    F[i, 1, 0] = g10
    F[i, 1, 1] = 1.0 + g11
    F[i, 0, 2] = 0.0
    F[i, 1, 2] = 0.0
    F[i, 2, 0] = 0.0
    F[i, 2, 1] = 0.0
    F[i, 2, 2] = x[i, 0] / X[i, 0] if axisymmetric else 1.0


@njit(cache=True)  # noqa: N802 (verbatim copy, commit 2bc423d)
def LEGACY_apply_gradient(x, X, F, ptr, idx, grad, sign, params):  # noqa: N802
    axisymmetric = params[0] > 0.0
    for i in prange(x.shape[0]):
        LEGACY_gradient_row(x, X, F, ptr, idx, grad, sign, axisymmetric, i)
    return 0.0


def _variant(source: str, directory: Path, name: str, swaps):
    src = source
    for new, old in swaps:
        if new not in src:
            raise SystemExit(f"the scene's step has no line {new!r}")
        src = src.replace(new, old)
    return import_source(src, directory, f"impactdem_step_s16_{name}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--across", type=int, default=24)
    ap.add_argument("--repeat", type=int, default=25)
    ap.add_argument("--steps", type=int, default=60)
    opt = ap.parse_args()
    print(f"load average before: {os.getloadavg()}")
    sim = plastic_taylor(opt.across)
    n = sim.lattice.n_elements
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    with tempfile.TemporaryDirectory() as tmp:
        source = Path(sim.module.SOURCE_PATH).read_text()
        mods = {"as is": sim.module,
                "scalar J2": _variant(source, Path(tmp), "j2", [(J2_NEW, J2_OLD)]),
                "old gather": _variant(source, Path(tmp), "g", [(G_NEW, G_OLD)]),
                "before": _variant(source, Path(tmp), "both", [(J2_NEW, J2_OLD), (G_NEW, G_OLD)])}
        args = sim.args()
        ix = sim.arg_names.index("x")

        def fresh():
            return [a.copy() if isinstance(a, np.ndarray) else a for a in args]

        x200 = {}
        for name, mod in mods.items():
            a = fresh()
            mod.run(200, sim.time, sim.dt, *a)
            x200[name] = a[ix]
        for name in list(mods)[1:]:
            print(f"  x after 200 steps, {name} against as is: max difference "
                  f"{np.abs(x200[name] - x200['as is']).max():.2e} m")
        best = dict.fromkeys(mods, math.inf)
        g_args = [sim.arrays[k] for k in ("x", "X")] + [sim.arrays["F"].copy()] + [
            sim.arrays[k] for k in ("strain.ptr", "strain.idx", "strain.grad", "strain.sign",
                                    "strain_recovery.params")]
        gather = {"apply_gradient as is": operator.apply_gradient,
                  "LEGACY_apply_gradient": LEGACY_apply_gradient}
        t_gather = dict.fromkeys(gather, math.inf)
        for _ in range(opt.repeat):
            for name, fn in gather.items():
                fn(*g_args)
                t0 = time.process_time()
                for _ in range(50):
                    fn(*g_args)
                t_gather[name] = min(t_gather[name], (time.process_time() - t0) / 50)
            for name, mod in mods.items():
                best[name] = min(best[name], cpu_seconds_per_step(mod, fresh(), sim.time,
                                                                  sim.dt, opt.steps))
    print(f"Taylor bar K = {opt.across} ({n} rings), 1 process, min of {opt.repeat}:")
    for name, t in best.items():
        print(f"  {name:10s} {1e9 * t / n:6.1f} ns per element-step = {n / t:.3g} "
              f"element-steps/s ({t / best['before']:.3f} of before)")
    for name, t in t_gather.items():
        print(f"  strain gather alone, {name}: {1e9 * t / n:5.1f} ns per element")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
