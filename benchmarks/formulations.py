"""Element-steps per second of each formulation on the Taylor bar, one thread.

    python benchmarks/formulations.py [--across 16] [--steps 2000]

Times the compiled step (``module.run``) only, after a warm-up, on the Taylor-bar lattice at
10 m/s (below yield, so no formulation blows up during the timing):
copper with J2 for mls-stress and mls-shear (plastic mls-shear is unstable in axisymmetry, so it
runs elastic, as do elastic and paper, which are refused above nu = 1/4 and run at nu = 0.2).
Reports each formulation's rate and its ratio to the elastic pairwise links measured in the same
process (the machine is shared; ratios are the stable figure).
"""

from __future__ import annotations

import argparse
import time
import tomllib
from pathlib import Path

from impactdem.config import scene_from_dict
from impactdem.engine import Simulation
from impactdem.plugins import get_plugins

SCENE = Path(__file__).resolve().parents[1] / "examples" / "taylor_bar.toml"
CASES = {
    "elastic": ({"model": "elastic"}, {"model": "elastic", "poisson_ratio": 0.2}),
    "paper": ({"model": "paper"}, {"poisson_ratio": 0.2}),
    "mls-shear": ({"model": "mls-shear"}, {"model": "elastic"}),
    "mls-stress": ({"model": "mls-stress", "alpha": 0.03}, {}),
}


def build(law: str, across: int) -> Simulation:
    data = tomllib.loads(SCENE.read_text())
    link, mat = CASES[law]
    data["link_law"] = dict(link)
    material = dict(data["material"], **mat)
    if material["model"] == "elastic":
        for k in ("yield_stress", "tangent_modulus"):
            material.pop(k, None)
    data["material"] = material
    data["lattice"]["elements_across"] = across
    data["allow_unstable"] = True
    data["initial"] = {"velocity": [0.0, -10.0]}  # elastic regime: the cost of the step itself
    return Simulation(scene_from_dict(data, get_plugins().registry, source=str(SCENE)))


def rate(sim: Simulation, steps: int, repeat: int = 3) -> float:
    sim.compute_forces()
    sim.module.run(10, 0.0, sim.dt, *sim.args())  # warm-up (compiled already; caches)
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        sim.module.run(steps, 0.0, sim.dt, *sim.args())
        best = min(best, time.perf_counter() - t)
    return steps * sim.lattice.n_elements / best


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--across", type=int, default=16)
    p.add_argument("--steps", type=int, default=2000)
    args = p.parse_args(argv)
    rates = {}
    for law in CASES:
        sim = build(law, args.across)
        rates[law] = rate(sim, args.steps)
        n = sim.lattice.n_elements
        print(f"{law:12s} {n} elements, {sim.lattice.n_links} links: "
              f"{rates[law]:.3g} element-steps/s ({rates[law] / rates['elastic']:.2f} x elastic)",
              flush=True)


if __name__ == "__main__":
    main()
