"""Contact force cost per element: the whole step of a lattice whose links are all broken and
which is slightly compressed, so that every element presses on its ~6 former neighbours, against
the same lattice with intact links and no contact (not a test; docs/performance.md, "Contact
force cost (issue 7)").

    NUMBA_NUM_THREADS=1 python benchmarks/bench_contact_force.py [--max 1000000] [--steps 1000]

Scene: plane-strain square of steel (E = 200 GPa, nu = 0.2, rho = 8000 kg/m^3), R = 1 mm,
elastic links; positions scaled by (1 - 1e-3) about the centroid at t = 0 (overlap 2e-3 R per
former link), at rest, no boundaries. "contact": failure max-stress + contact coulomb
(friction 0.3, default skin 0.5 R), every link broken before the run (contact list rebuilt with
no exclusions); "intact": no failure, no contact. ns per element-step = wall time of
``advance`` / (steps x elements), best of ``--repeat``, after a warm-up call that compiles;
rebuilds per 1000 steps counted on the contact case during the timed steps (the body expands
as the overlaps push it apart).
"""

from __future__ import annotations

import argparse
import math
import time

from impactdem.analysis import scenes

R = 1e-3


def square(n: int, contact: bool) -> dict:
    side = math.sqrt(n * 2.0 * math.sqrt(3.0)) * R  # cell area 2 sqrt(3) R^2
    data = {"name": "bench", "body": {"shape": "rectangle", "width": side, "height": side},
            "lattice": {"section_radius": R},
            "material": {"model": "elastic", "density": 8000.0, "youngs_modulus": 200e9,
                         "poisson_ratio": 0.2},
            "link_law": {"model": "elastic"}, "time": {"end": 1.0},
            "health": {"energy_growth": 1e9}}
    if contact:
        data["failure"] = {"model": "max-stress", "tensile_strength": 1e20,
                           "compressive_strength": 1e20}
        data["contact"] = {"model": "coulomb", "friction": 0.3}
    return data


def prepare(n: int, contact: bool):
    sim = scenes.make(square(n, contact))
    a = sim.arrays
    c = a["X"].mean(axis=0)
    a["x"][:] = c + (a["X"] - c) * (1.0 - 1e-3)
    if contact:
        a["intact"][:] = 0
        sim._after_chunk(1, 0)  # the engine's own event: contact list and topology rebuilt
    sim.compute_forces()
    return sim


def time_case(n: int, contact: bool, steps: int, repeat: int) -> dict:
    sim = prepare(n, contact)
    dt = 0.5 * sim.dt_crit
    sim.advance(2, dt)  # warm-up (compiled already at setup; first call overheads)
    best = math.inf
    r0 = getattr(sim, "contact_rebuilds", 0)
    for _ in range(repeat):
        t0 = time.perf_counter()
        sim.advance(steps, dt)
        best = min(best, time.perf_counter() - t0)
    rebuilds = getattr(sim, "contact_rebuilds", 0) - r0
    out = {"n": sim.lattice.n_elements, "ns": best / (steps * sim.lattice.n_elements) * 1e9,
           "rebuilds_per_1000": 1000.0 * rebuilds / (steps * repeat)}
    if contact:
        out["pairs"] = sim.arrays["pairs"].shape[0] / sim.lattice.n_elements
    return out


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--max", type=float, default=1e6)
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--repeat", type=int, default=2)
    args = p.parse_args()
    print("| elements | intact, no contact [ns/elt-step] | all broken + contact [ns/elt-step]"
          " | ratio | candidate pairs / element | rebuilds / 1000 steps |")
    print("|---|---|---|---|---|---|")
    n = 1000
    while n <= args.max:
        steps = max(20, int(args.steps * min(1.0, 1e4 / n)))
        plain = time_case(n, False, steps, args.repeat)
        cont = time_case(n, True, steps, args.repeat)
        print(f"| {cont['n']} | {plain['ns']:.0f} | {cont['ns']:.0f} | "
              f"{cont['ns'] / plain['ns']:.1f} | {cont['pairs']:.2f} | "
              f"{cont['rebuilds_per_1000']:.1f} |", flush=True)
        n *= 10


if __name__ == "__main__":
    main()
