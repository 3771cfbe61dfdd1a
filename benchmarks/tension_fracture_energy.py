"""Dissipated fracture energy in uniaxial tension against element size (issue 7, check 1).

A notched plane-strain bar (two V-notches at mid-height, 20 % of the width deep each) of elastic
links is pulled to failure with ``max-stress`` (brittle) and with ``cohesive`` (G_c), at three
resolutions. Printed: the fracture energy, the energy of the links that broke (the crack) and
of those that only softened (the diffuse zone), against G_c x ligament area; the energy balance.

    python benchmarks/tension_fracture_energy.py [--gc 100] [--safety 0.5]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from impactdem.analysis import scenes  # noqa: E402

E, RHO, NU, SIGMA_T = 200e9, 8000.0, 0.2, 100e6
W, H = 2e-3, 8e-3


def notched_bar(model: str, across: int, gc: float, safety: float) -> dict:
    dn, hw = 0.2 * W, 0.05 * W
    verts = [[0, 0], [W, 0], [W, H / 2 - hw], [W - dn, H / 2], [W, H / 2 + hw], [W, H],
             [0, H], [0, H / 2 + hw], [dn, H / 2], [0, H / 2 - hw]]
    T = 80 * H / math.sqrt(E / RHO)
    failure = {"model": model, "tensile_strength": SIGMA_T, "compressive_strength": 10 * SIGMA_T}
    if model == "cohesive":
        failure["fracture_energy"] = gc
    return {"name": "notched", "body": {"shape": "polygon", "vertices": verts},
            "lattice": {"elements_across": across},
            "material": {"model": "elastic", "density": RHO, "youngs_modulus": E,
                         "poisson_ratio": NU},
            "link_law": {"model": "elastic"}, "failure": failure,
            "boundary": [{"model": "fixed", "face": "bottom", "components": ["y"]},
                         {"model": "velocity", "face": "top",
                          "velocity": [0.0, 2 * SIGMA_T / E * H / T], "components": ["y"],
                          "ramp_time": 0.2 * T}],
            "time": {"end": 1.5 * T, "safety_factor": safety}, "output": {"frames": 30}}


def main(gc: float, safety: float) -> None:
    lig = W - 2 * 0.2 * W
    print(f"G_c = {gc} J/m^2, ligament {lig * 1e3:.2f} mm x 1 m: G_c A = {gc * lig:.4g} J; "
          f"safety factor {safety}")
    print("| model | K | R [um] | fracture energy [J] | / (G_c A) | links broken | links "
          "softened only | balance | wall [s] |")
    print("|---|---|---|---|---|---|---|---|---|")
    for model in ("max-stress", "cohesive"):
        for across in (6, 12, 24):
            t0 = time.perf_counter()
            sim = scenes.make(notched_bar(model, across, gc, safety))
            s = sim.run()
            a = sim.arrays
            broken = int((a["intact"] == 0).sum())
            soft = int(((a.get("link_scale", np.ones(1)) < 1) & (a["intact"] == 1)).sum()) \
                if "link_scale" in a else 0
            frac = s["energy"]["fracture"]
            print(f"| {model} | {across} | {1e6 * sim.lattice.section_radius:.0f} | {frac:.4g} | "
                  f"{frac / (gc * lig):.3g} | {broken} | {soft} | "
                  f"{100 * s['energy_balance_error']:.2f} % | {time.perf_counter() - t0:.1f} |")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--gc", type=float, default=100.0)
    ap.add_argument("--safety", type=float, default=0.5)
    args = ap.parse_args()
    main(args.gc, args.safety)
