"""Copper Taylor bar in 3D as a quarter model (issue 13; docs/validation.md §13.8).

    NUMBA_NUM_THREADS=1 python benchmarks/quarter_bar_3d.py N [--frames 20] [--fit]
        [--centre-rule] [--whole] [--end-offset deformed|reference] [--safety 0.5] [--json out.json]

R0 = 3.2 mm, L0 = 32.4 mm, 227 m/s onto a rigid wall, rho 8930, E 117 GPa, nu 0.35,
sigma_y 400 MPa, E_t 100 MPa, 80 us (physics.md R6); cylinder-3d cut by x = 0 and y = 0 with
symmetry-plane conditions (``--whole``: the whole bar), FCC with N grid steps across the
radius, mls-stress-3d + Hencky J2, frictionless rigid-wall-3d. Cell volumes: the lattice
default ``clip_volume`` (cells near the curved surface get the body's volume nearest to their
centre); ``--centre-rule`` turns it off;
``--fit``: ``fit_volume = true`` (the curved surface layer scaled to the bar's volume). Prints
L_f (F-carried end faces), R_max surf (the F-carried reference cylinder surface points) and
R_max c+R (largest centre radius + R) [mm]
(analysis/taylor3d.py), steps, wall and CPU seconds (time.process_time of this process, set-up
and run) and element-steps/s.
"""

from __future__ import annotations

import argparse
import json
import math
import time

from impactdem.analysis import scenes, taylor3d, three_d

R0, L0 = 3.2e-3, 32.4e-3
#: Axisymmetric reference FE (docs/validation.md §12.1, Richardson): L_f, R_max [m]
FE_LENGTH, FE_RADIUS = 21.4619e-3, 7.3677e-3


def scene(n: int, frames: int = 20, safety: float = 0.5, fit: bool = False,
          end_offset: str = "deformed", clip: bool = True, whole: bool = False) -> dict:
    cut = [] if whole else ["x", "y"]
    return {
        "name": f"taylor3d_quarter_N{n}",
        "body": {"shape": "cylinder-3d", "radius": R0, "length": L0,
                 "symmetry": cut, "velocity": [0.0, 0.0, -227.0]},
        "lattice": {"model": "fcc", "elements_across": n, "fit_volume": fit,
                    "clip_volume": clip},
        "material": dict(three_d.COPPER),
        "strain_recovery": {"model": "least-squares-3d"},
        "link_law": {"model": "mls-stress-3d"},
        "boundary": [{"model": "symmetry-plane", "axis": a} for a in cut]
        + [{"model": "rigid-wall-3d", "axis": "z", "position": 0.0, "end_offset": end_offset}],
        "time": {"end": 80e-6, "safety_factor": safety},
        "output": {"frames": frames},
        "health": {"inversion": "off"},
    }


def run(n: int, **kw) -> dict:
    """One run; the observables, counts and times."""
    c0, t0 = time.process_time(), time.perf_counter()
    sim = scenes.make(scene(n, **kw))
    setup_wall, setup_cpu = time.perf_counter() - t0, time.process_time() - c0
    c1 = time.process_time()
    s = sim.run()
    run_cpu = time.process_time() - c1
    obs = taylor3d.observables(sim, R0)
    return {"N": n, **kw, "elements": sim.lattice.n_elements, "steps": s["steps"],
            "setup_wall_s": setup_wall, "setup_cpu_s": setup_cpu, "run_wall_s":
            s["wall_time_s"], "run_cpu_s": run_cpu,
            "element_steps_per_cpu_s": s["steps"] * sim.lattice.n_elements / run_cpu,
            "energy_balance": s["energy_balance_error"], **obs,
            "volume_fraction": float(sim.lattice.volume.sum() / (
                math.pi * R0 ** 2 * L0 / (1 if kw.get("whole") else 4)))}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("N", type=int)
    p.add_argument("--frames", type=int, default=20)
    p.add_argument("--fit", action="store_true")
    p.add_argument("--centre-rule", action="store_true")
    p.add_argument("--whole", action="store_true", help="the whole bar (no symmetry planes)")
    p.add_argument("--end-offset", default="deformed", choices=("deformed", "reference"))
    p.add_argument("--safety", type=float, default=0.5)
    p.add_argument("--json")
    a = p.parse_args()
    r = run(a.N, frames=a.frames, safety=a.safety, fit=a.fit, end_offset=a.end_offset,
            clip=not a.centre_rule, whole=a.whole)
    tag = (" fit_volume" if a.fit else "") + (" centre rule" if a.centre_rule else "") \
        + (" whole bar" if a.whole else "")
    print(f"N = {a.N}{tag}, end offset {a.end_offset}, "
          f"safety {a.safety}, {a.frames} frames: {r['elements']} elements, {r['steps']} steps; "
          f"set-up {r['setup_cpu_s']:.1f} CPU-s, run {r['run_cpu_s']:.1f} CPU-s "
          f"({r['run_wall_s']:.1f} s wall), {r['element_steps_per_cpu_s']:.3g} "
          f"element-steps/CPU-s, energy balance {100 * r['energy_balance']:.3f} %, volume "
          f"{r['volume_fraction']:.4f}")
    print(f"  L_f = {1e3 * r['length_m']:.3f} mm ({100 * (r['length_m'] / FE_LENGTH - 1):+.2f} %)"
          f", R_max surf = {1e3 * r['max_radius_surface_m']:.3f} mm "
          f"({100 * (r['max_radius_surface_m'] / FE_RADIUS - 1):+.2f} %), R_max c+R = "
          f"{1e3 * r['max_radius_m']:.3f} mm ({100 * (r['max_radius_m'] / FE_RADIUS - 1):+.2f} %)")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(r, fh, indent=1)


if __name__ == "__main__":
    main()
