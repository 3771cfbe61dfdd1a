"""Johnson-Cook copper Taylor bar in 3D (quarter model) beside the axisymmetric JC run
(issue 13: plugin materials in 3D; docs/validation.md §13.16).

    NUMBA_NUM_THREADS=1 python benchmarks/taylor_jc_3d.py N [--axisym K] [--fit] [--json out]

OFHC copper of Johnson & Cook (1983) with adiabatic heating (the plugin's defaults and
plugins/impactdem-johnson-cook/examples/taylor_bar_jc.toml: rho 8960, E 124 GPa, nu 0.34,
A 90 MPa, B 292 MPa, n 0.31, C 0.025, m 1.09, beta 0.9), R0 = 3.2 mm, L0 = 32.4 mm, 227 m/s
onto a frictionless rigid wall, 80 us, safety 0.5. 3D: benchmarks/quarter_bar_3d.py's quarter
cylinder (FCC, N grid steps across the radius, mls-stress-3d, whose element stress is the
plugin's stress_setup_3d); axisymmetric: the plugin's example at K columns (default K = N)
with mls-stress. Prints L_f, R_max (3D: the F-carried surface, analysis/taylor3d.py; axisym:
the engine's surface radius), the largest temperature and plastic strain, CPU seconds.
Needs the plugin (pip install -e plugins/impactdem-johnson-cook).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time
import tomllib

import numpy as np
import quarter_bar_3d as qb

from impactdem.analysis import scenes, taylor3d

JC = {"model": "johnson-cook", "density": 8960.0, "youngs_modulus": 124e9,
      "poisson_ratio": 0.34, "A": 90e6, "B": 292e6, "n": 0.31, "C": 0.025,
      "reference_strain_rate": 1.0, "m": 1.09, "room_temperature": 298.0,
      "melting_temperature": 1356.0, "heat_capacity": 383.0, "taylor_quinney": 0.9}
EXAMPLE = (pathlib.Path(__file__).resolve().parents[1] / "plugins" / "impactdem-johnson-cook"
           / "examples" / "taylor_bar_jc.toml")


def _fields(sim) -> dict:
    a = sim.arrays
    out = {}
    for name in ("temperature", "plastic_strain"):
        arr, col = sim.outputs[name][:2]
        out[f"{name}_max"] = float(np.max(a[arr][:, col]))
    return out


def run_3d(n: int, fit: bool = False, frames: int = 20) -> dict:
    data = qb.scene(n, frames=frames, fit=fit)
    data["name"] = f"taylor_jc_3d_quarter_N{n}"
    data["material"] = dict(JC)
    c0 = time.process_time()
    sim = scenes.make(data)
    s = sim.run()
    obs = taylor3d.observables(sim, qb.R0)
    return {"model": "3D quarter", "N": n, "elements": sim.lattice.n_elements,
            "steps": s["steps"], "cpu_s": time.process_time() - c0,
            "energy_balance": s["energy_balance_error"], "L_f_mm": 1e3 * obs["length_m"],
            "R_max_mm": 1e3 * obs["max_radius_surface_m"], **_fields(sim)}


def run_axisym(k: int, frames: int = 20) -> dict:
    data = tomllib.loads(EXAMPLE.read_text())
    data["lattice"]["elements_across"] = k
    data["output"] = {"frames": frames}
    c0 = time.process_time()
    sim = scenes.make(data)
    s = sim.run()
    obs = sim.observables()
    return {"model": "axisymmetric", "N": k, "elements": sim.lattice.n_elements,
            "steps": s["steps"], "cpu_s": time.process_time() - c0,
            "energy_balance": s["energy_balance_error"], "L_f_mm": 1e3 * obs["length_m"],
            "R_max_mm": 1e3 * obs.get("max_radius_surface_m", obs["max_radius_m"]),
            **_fields(sim)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("N", type=int)
    p.add_argument("--axisym", type=int, default=None, help="K of the axisymmetric run")
    p.add_argument("--fit", action="store_true")
    p.add_argument("--json")
    a = p.parse_args()
    rows = [run_3d(a.N, fit=a.fit), run_axisym(a.axisym or a.N)]
    for r in rows:
        print(f"{r['model']:>13} N = {r['N']:2d}: {r['elements']:6d} elements, "
              f"{r['steps']:6d} steps, {r['cpu_s']:7.1f} CPU-s, L_f = {r['L_f_mm']:.3f} mm, "
              f"R_max = {r['R_max_mm']:.3f} mm, T_max = {r['temperature_max']:.0f} K, "
              f"eps_p max = {r['plastic_strain_max']:.2f}, energy balance "
              f"{100 * r['energy_balance']:.3f} %")
    if a.json:
        pathlib.Path(a.json).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
