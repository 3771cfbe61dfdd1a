"""The engine-written link loop against the hand-written kernels it replaced, in one process.

Issue 7 moved the loop over the links (geometry prologue, intact mask, force scatter) out of the
link laws into the generated step (engine/codegen.py); a law now gives only the per-link body.
This script times, on the same arrays, the hand-written kernels of the last release before that
change (copied verbatim below as LEGACY_*) against the generated loops, for the elastic law on a
1e5-link plane-strain block and for Mode H (stabilisation links + stress scatter) on the Taylor
bar at K = 16, plus the whole Taylor step. Ratios > 1 mean the generated loop is faster.

    python benchmarks/bench_link_loop.py [--repeat 7]
"""

from __future__ import annotations

import argparse
import functools
import math

from numba import njit

from impactdem.bench import bench_simulation, best_seconds
from impactdem.config import load_scene
from impactdem.engine import Simulation
from impactdem.models.links.scatter import scatter_dEdF


@njit(cache=True)
def LEGACY_link_forces(x, X, f, links, table):  # noqa: N802 (verbatim copy, release 4a7f3ec)
    e = 0.0
    for l in range(links.shape[0]):
        i = links[l, 0]
        j = links[l, 1]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        d = math.sqrt(dx * dx + dy * dy)
        kn = table[l, 0]
        ks = table[l, 1]
        dn = d - table[l, 2]
        us = ((dx - (X[j, 0] - X[i, 0])) * table[l, 3] + (dy - (X[j, 1] - X[i, 1])) * table[l, 4])
        fn = kn * dn / d
        fs = ks * us
        fx = fn * dx + fs * table[l, 3]
        fy = fn * dy + fs * table[l, 4]
        f[i, 0] += fx
        f[i, 1] += fy
        f[j, 0] -= fx
        f[j, 1] -= fy
        e += 0.5 * (kn * dn * dn + ks * us * us)
    return e


@njit(fastmath={"nsz", "arcp", "contract", "reassoc"})
def LEGACY_mls_stress_forces(x, X, f, links, F, P, volume, ptr, idx, grad, sign, dEdF, table,  # noqa: N802
                             params):
    axisym = params[0] > 0.0
    n = x.shape[0]
    dEdF[:, :, :] = 0.0
    e = 0.0
    for l in range(links.shape[0]):
        i = links[l, 0]
        j = links[l, 1]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        d = math.sqrt(dx * dx + dy * dy)
        X0 = X[j, 0] - X[i, 0]
        X1 = X[j, 1] - X[i, 1]
        y0 = 0.5 * ((F[i, 0, 0] + F[j, 0, 0]) * X0 + (F[i, 0, 1] + F[j, 0, 1]) * X1)
        y1 = 0.5 * ((F[i, 1, 0] + F[j, 1, 0]) * X0 + (F[i, 1, 1] + F[j, 1, 1]) * X1)
        ly = math.sqrt(y0 * y0 + y1 * y1)
        k = table[l, 0]
        fl = k * (d - ly)
        e += 0.5 * fl * (d - ly)
        fx = fl * dx / d
        fy = fl * dy / d
        f[i, 0] += fx
        f[i, 1] += fy
        f[j, 0] -= fx
        f[j, 1] -= fy
        h = -0.5 * fl / ly
        for a in range(2):
            ya = y0 if a == 0 else y1
            dEdF[i, a, 0] += h * ya * X0
            dEdF[i, a, 1] += h * ya * X1
            dEdF[j, a, 0] += h * ya * X0
            dEdF[j, a, 1] += h * ya * X1
    for i in range(n):
        V = volume[i]
        for a in range(2):
            for b in range(2):
                dEdF[i, a, b] += V * P[i, a, b]
        if axisym:
            f[i, 0] -= V * P[i, 2, 2] / X[i, 0]
    scatter_dEdF(f, dEdF, ptr, idx, grad, sign)
    return e


best = functools.partial(best_seconds, min_time=0.1)  # [s] per sample


def main(repeat: int = 7) -> None:
    sim = bench_simulation(100_000)
    a = sim.arrays
    loop, names = sim.link_loop()
    args = [a[k] for k in names]
    t_new = best(lambda: loop(*args), repeat)
    t_old = best(lambda: LEGACY_link_forces(a["x"], a["X"], a["f"], a["links"],
                                            a["link_law.table"]), repeat)
    print(f"elastic, {a['links'].shape[0]} links: legacy {1e9 * t_old / a['links'].shape[0]:.3g} "
          f"ns/link, generated {1e9 * t_new / a['links'].shape[0]:.3g} ns/link, "
          f"ratio legacy/generated {t_old / t_new:.3f}")

    tb = Simulation(load_scene("examples/taylor_bar.toml"))
    a = tb.arrays
    a["x"][:] = a["X"] * 1.001
    tb.compute_forces()  # F and P at a strained state
    k = {n: a[n] for n in a}
    def legacy():
        LEGACY_mls_stress_forces(
            k["x"], k["X"], k["f"], k["links"], k["F"], k["P"], k["volume"], k["strain.ptr"],
            k["strain.idx"], k["strain.grad"], k["strain.sign"], k["link_law.dEdF"],
            k["link_law.table"], k["link_law.params"])
    loop, names = tb.link_loop()
    largs = [a[n] for n in names]
    elem = [kern for p, kern in tb.kernels if p == "link_law" and kern.phase == "internal"][0]
    eargs = [a[n if not n.startswith("self.") else "link_law." + n[5:]] for n in elem.args]

    def generated():
        loop(*largs)
        elem.function(*eargs)

    t_old = best(legacy, repeat)
    t_new = best(generated, repeat)
    n = a["x"].shape[0]
    print(f"Mode H link forces, Taylor bar K=16 ({n} rings): legacy {1e9 * t_old / n:.3g} "
          f"ns/element, generated {1e9 * t_new / n:.3g} ns/element, ratio legacy/generated "
          f"{t_old / t_new:.3f}")
    steps = 50
    t_step = best(lambda: tb.module.run(steps, 0.0, 1e-12, *tb.args()), repeat)
    print(f"Taylor bar K=16 whole step: {steps * n / t_step:.3g} element-steps/s")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=7)
    main(ap.parse_args().repeat)
