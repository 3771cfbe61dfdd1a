"""Cost of the 3D failure check (docs/performance.md, "3D failure check (issue 13)").

    NUMBA_NUM_THREADS=1 python benchmarks/tension_3d_overhead.py [--across 12]

The 3D tension bar (analysis/tension3d.py, 2 x 2 x 8 mm box, K steps across) at a quarter of its
loading, paper-3d and mls-stress-3d: best seconds of one call of the failure kernels on that
state, one thread: ``element_stress_check3`` with strengths far above the stress (the
Gershgorin bound skips every eigen-solve, the common case), and with every link in the 45-degree
cone given a strength just above its tension (every such link is solved, none breaks: the cost
right before a failure); ``virial_stress3`` (paper-3d's element stress); and the whole step
without a failure model, for scale. Kernel times are robust on a shared machine where whole-step
timings are not (best of 5 samples).
"""

from __future__ import annotations

import argparse

import numpy as np

from impactdem.analysis import scenes, tension3d
from impactdem.bench import best_seconds
from impactdem.models.failure.kernels3d import (
    element_stress_check3,
    link_tension3,
    virial_stress3,
)


def loaded(law: str, K: int, failure: bool = True):
    """The bar at a quarter of its loading (strengths out of reach: nothing breaks)."""
    data = tension3d.bar(law, across=K)
    if failure:
        data["failure"].update(tensile_strength=1e12, compressive_strength=1e13)
    else:
        data.pop("failure")
    sim = scenes.make(data)
    sim.compute_forces()
    dt = 0.5 * sim.dt_crit
    sim.advance(int(0.25 * data["time"]["end"] / dt), dt)
    return sim, dt


def costs(law: str, K: int) -> dict:
    sim, _ = loaded(law, K)
    a = sim.arrays
    sig = a["link_law.sigma"] if "link_law.sigma" in a else a["failure.sigma"]
    links = a["links"]

    def check(strength):
        return lambda: element_stress_check3(
            0.0, a["x"], a["X"], links, a["intact"], a["break_time"], a["break_mode"], sig,
            a["free"], a["failure.eptr"], a["failure.elid"], strength, a["failure.params"])

    w, v = np.empty(3), np.empty((3, 3))
    d = a["x"][links[:, 1]] - a["x"][links[:, 0]]
    s1 = np.array([link_tension3(sig, i, j, *dd, True, w, v)
                   for (i, j), dd in zip(links, d, strict=True)])
    near = np.where(np.isfinite(s1), s1 * (1.0 + 1e-9) + 1.0, 1e12)
    out = {"n": sim.lattice.n_elements, "links": links.shape[0],
           "solved": int(np.isfinite(s1).sum()),
           "skip": best_seconds(check(np.full(links.shape[0], 1e12)), 5),
           "near": best_seconds(check(near), 5)}
    assert a["intact"].all(), "the measurement broke links"
    if "failure.halved" in a:
        s = np.zeros_like(sig)
        out["virial"] = best_seconds(lambda: virial_stress3(
            a["x"], links, a["intact"], a["link_f"], a["volume"], a["failure.halved"],
            a["failure.T"], a["failure.use_T"], s, a["failure.virial_schedule"]), 5)
    plain, dt = loaded(law, K, failure=False)
    out["step"] = best_seconds(lambda: plain.advance(20, dt), 5) / 20
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--across", type=int, default=12)
    args = p.parse_args()
    print("| link law | K | elements / links | step without failure [ms] | check, all skipped "
          "[ms] | check, every cone link solved [ms] (solves) | virial [ms] |")
    print("|---|---|---|---|---|---|---|")
    for law in ("paper-3d", "mls-stress-3d"):
        c = costs(law, args.across)
        vir = f"{1e3 * c['virial']:.3f}" if "virial" in c else "-"
        print(f"| {law} | {args.across} | {c['n']} / {c['links']} | {1e3 * c['step']:.3f} | "
              f"{1e3 * c['skip']:.3f} | {1e3 * c['near']:.3f} ({c['solved']}) | {vir} |",
              flush=True)


if __name__ == "__main__":
    main()
