"""Taylor bar with Johnson-Cook OFHC copper: DEM (this plugin, mls-stress) vs the in-project
axisymmetric FE reference (impactdem.reference, its own Johnson-Cook implementation) at the same
resolution (K columns across the radius; FE K x 10K quads), plus the effect of C = 0 and of no
heating. Prints a markdown table and writes the numbers as JSON (docs/validation.md).

    python plugins/impactdem-johnson-cook/validation/taylor_bar.py [--out results.json]

Wall time on the shared 2-core box: ~12 min (the FE at K = 16 dominates).
Observables: L_f [mm] (DEM: max(z + c) - min(z - c); FE: max z), R_max [mm] (DEM: reconstructed
surface; FE: max node r), temperature at the impact face [K]: maximum over the elements of the
bottom row and its on-axis value (DEM: bottom-face rings; FE: the Gauss-point mean of the
bottom-row quads).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

from impactdem.config import load_scene
from impactdem.engine import Simulation
from impactdem.reference import FEConfig, JohnsonCookLaw, run_taylor_fe

SCENE = Path(__file__).resolve().parents[1] / "examples" / "taylor_bar_jc.toml"
VARIANTS = {"JC": {}, "C = 0": {"C": 0.0}, "no heating": {"taylor_quinney": 0.0}}


def dem(K: int, **law) -> dict:
    sets = [f"lattice.elements_across={K}", "output.frames=10"]
    sets += [f"material.{k}={v}" for k, v in law.items()]
    sim = Simulation(load_scene(SCENE, sets))
    t0 = time.perf_counter()
    s = sim.run()
    T = sim.output_field("temperature")
    bottom = sim.lattice.faces["bottom"]
    axis = bottom[np.argmin(sim.lattice.positions[bottom, 0])]
    return {"L_f_mm": 1e3 * s["length_m"], "R_max_mm": 1e3 * s["max_radius_surface_m"],
            "T_face_max_K": float(T[bottom].max()), "T_face_axis_K": float(T[axis]),
            "T_max_K": float(T.max()), "eps_p_max": float(sim.output_field("plastic_strain").max()),
            "energy_balance": s["energy_balance_error"], "wall_s": time.perf_counter() - t0,
            "elements": sim.lattice.n_elements}


def fe(K: int, **law) -> dict:
    jc = dataclasses.replace(JohnsonCookLaw(), **law)
    r = run_taylor_fe(FEConfig(density=8960.0, youngs_modulus=124e9, poisson_ratio=0.34,
                               johnson_cook=jc, n_radial=K, n_axial=10 * K), n_frames=10)
    Tb = r.temperature[:K].mean(axis=1)  # bottom row of quads (element index j * K + i)
    return {"L_f_mm": 1e3 * r.length_m, "R_max_mm": 1e3 * r.max_radius_m,
            "T_face_max_K": float(Tb.max()), "T_face_axis_K": float(Tb[0]),
            "T_max_K": float(r.temperature.max()), "eps_p_max": r.max_plastic_strain,
            "energy_balance": float(r.energy_error[-1]), "wall_s": r.wall_time_s}


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--resolutions", default="8,12,16")
    ap.add_argument("--variants-at", type=int, default=8)
    ap.add_argument("--out", default="")
    args = ap.parse_args(argv)
    rows = []
    for K in map(int, args.resolutions.split(",")):
        for name, law in VARIANTS.items():
            if name != "JC" and K != args.variants_at:
                continue
            for method, fn in (("DEM", dem), ("FE", fe)):
                res = fn(K, **law)
                rows.append({"K": K, "law": name, "method": method, **res})
                print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    print("| K | law | method | L_f [mm] | R_max [mm] | T face max [K] | T face axis [K] | "
          "T max [K] | eps_p max | wall [s] |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['K']} | {r['law']} | {r['method']} | {r['L_f_mm']:.2f} | "
              f"{r['R_max_mm']:.2f} | {r['T_face_max_K']:.0f} | {r['T_face_axis_K']:.0f} | "
              f"{r['T_max_K']:.0f} | {r['eps_p_max']:.2f} | {r['wall_s']:.0f} |")
    if args.out:
        Path(args.out).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
