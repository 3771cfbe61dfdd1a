"""The vectorised J2 Hencky update (models/j2_blocks.py) against the element-at-a-time update
with libm's log/exp (models/plasticity.j2_hencky_stress_scalar), on the same arrays in one
process: the stress kernel alone and the whole Mode H step.

The Taylor bar of examples/taylor_bar.toml at ``--across`` columns is stepped 3 us into the
impact (plastic corner). The script checks that both updates give P, sigma and the plastic state
to round-off (1e-12 of the largest entry: the Hencky strain of a b_e near I carries an absolute
round-off of ~1e-16 from b_e itself, times K), then times, interleaved, the stress kernel alone
(ns per element) and the whole step of the generated module against the same module with the
scalar update imported in its place (ns per element-step); minimum of ``--repeat`` samples,
load average printed before and after.

    NUMBA_NUM_THREADS=1 python benchmarks/bench_j2_vector.py [--across 24] [--repeat 25]
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from impactdem.bench import import_source, plastic_taylor
from impactdem.models.j2_blocks import j2_hencky_stress
from impactdem.models.plasticity import j2_hencky_stress_scalar

NEW = "from impactdem.models.j2_blocks import j2_hencky_stress as k"
OLD = "from impactdem.models.plasticity import j2_hencky_stress_scalar as k"


def compare(opt, kernels: dict, swap: tuple[str, str], stem: str, tol: float) -> dict:
    """Two stress updates on the plastic Taylor state: ``kernels`` = {label: kernel} (the first
    timed with the engine's step module, the second with the module whose import line
    ``swap[0]`` is replaced by ``swap[1]``); checks P, sigma and the state agree to ``tol`` of
    the largest entry, prints and returns the best kernel and step times [s] per label."""
    sim = plastic_taylor(opt.across)
    a = sim.arrays
    F, volume, params = a["F"], a["volume"], a["material.params"]
    state0 = a["material.state"].copy()
    n = F.shape[0]

    def kernel_args():
        return (F, np.zeros((n, 3, 3)), np.zeros((n, 4)), state0.copy(), volume,
                np.zeros_like(a["energy"]), params)

    (la, ka), (lb, kb) = kernels.items()
    new, old = kernel_args(), kernel_args()
    e_new, e_old = ka(*new), kb(*old)
    for k, name in ((1, "P"), (2, "sigma"), (3, "state")):
        err = np.abs(new[k] - old[k]).max() / np.abs(old[k]).max()
        print(f"  {name}: {la} within {err:.1e} of {lb} (relative to the largest entry)")
        assert err < tol
    assert abs(e_new - e_old) <= tol * abs(e_old)
    print(f"  plastic elements in this state: {(state0[:, 4] > 0).mean():.0%}")
    source = Path(sim.module.SOURCE_PATH).read_text()
    other = source.replace(*swap)
    if other == source:
        raise SystemExit(f"the scene's step does not import {swap[0]!r}")
    with tempfile.TemporaryDirectory() as tmp:
        mods = {la: sim.module, lb: import_source(other, tmp, stem)}
        args = sim.args()
        t_kernel = dict.fromkeys(mods, math.inf)
        t_step = dict.fromkeys(mods, math.inf)
        for _ in range(opt.repeat):
            for name, mod in mods.items():
                kargs = kernel_args()
                kernels[name](*kargs)
                t0 = time.perf_counter()
                for _ in range(20):
                    kernels[name](*kargs)
                t_kernel[name] = min(t_kernel[name], (time.perf_counter() - t0) / 20)
                s = [v.copy() if isinstance(v, np.ndarray) else v for v in args]
                mod.run(2, sim.time, sim.dt, *s)
                t0 = time.perf_counter()
                mod.run(opt.steps, sim.time, sim.dt, *s)
                t_step[name] = min(t_step[name], (time.perf_counter() - t0) / opt.steps)
    print(f"Taylor bar K = {opt.across} ({n} rings), 1 process, min of {opt.repeat}:")
    for name in mods:
        print(f"  {name:7s} stress kernel {1e9 * t_kernel[name] / n:6.1f} ns per element; whole "
              f"step {1e9 * t_step[name] / n:6.1f} ns per element-step = "
              f"{n / t_step[name]:.3g} element-steps/s")
    print(f"  {la} / {lb} time: stress kernel {t_kernel[la] / t_kernel[lb]:.3f}, "
          f"whole step {t_step[la] / t_step[lb]:.3f}")
    return {"kernel": t_kernel, "step": t_step}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--across", type=int, default=24)
    ap.add_argument("--repeat", type=int, default=25)
    ap.add_argument("--steps", type=int, default=60)
    opt = ap.parse_args()
    print(f"load average before: {os.getloadavg()}")
    compare(opt, {"vector": j2_hencky_stress, "scalar": j2_hencky_stress_scalar}, (NEW, OLD),
            "impactdem_step_scalar_j2", 1e-12)
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
