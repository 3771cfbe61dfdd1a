"""Copper Taylor bar in 3D as a quarter model (issue 13; exploratory, not a converged study).

    NUMBA_NUM_THREADS=1 python benchmarks/quarter_bar_3d.py N [frames] [fit]

``fit``: lattice ``fit_volume = true`` (the surface layer's cells scaled to the bar's volume).

R0 = 3.2 mm, L0 = 32.4 mm, 227 m/s onto a rigid wall, rho 8930, E 117 GPa, nu 0.35,
sigma_y 400 MPa, E_t 100 MPa, 80 us (physics.md R6); cylinder-3d cut by x = 0 and y = 0 with
symmetry-plane conditions, FCC with N grid steps across the radius, mls-stress-3d + Hencky J2,
frictionless rigid-wall-3d. The engine's compression measure for the time step is 2D
(validation.md §13.8), so dt follows the impact only through the power-iteration recalibration
at every frame: many frames and a low safety factor are used. Prints L_f (max z + c - min z + c,
c the offset to the end face) and R_max (largest centre radius + R) [mm].
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from impactdem.analysis import scenes, three_d


def scene(n: int, frames: int, safety: float = 0.3, fit: bool = False) -> dict:
    return {
        "name": f"taylor3d_quarter_N{n}",
        "body": {"shape": "cylinder-3d", "radius": 3.2e-3, "length": 32.4e-3,
                 "symmetry": ["x", "y"], "velocity": [0.0, 0.0, -227.0]},
        "lattice": {"model": "fcc", "elements_across": n, "fit_volume": fit},
        "material": dict(three_d.COPPER),
        "strain_recovery": {"model": "least-squares-3d"},
        "link_law": {"model": "mls-stress-3d"},
        "boundary": [{"model": "symmetry-plane", "axis": "x"},
                     {"model": "symmetry-plane", "axis": "y"},
                     {"model": "rigid-wall-3d", "axis": "z", "position": 0.0}],
        "time": {"end": 80e-6, "safety_factor": safety},
        "output": {"frames": frames},
        "health": {"inversion": "off"},
    }


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 4
    frames = int(sys.argv[2]) if len(sys.argv) > 2 else 400
    fit = len(sys.argv) > 3 and sys.argv[3] == "fit"
    t0 = time.perf_counter()
    sim = scenes.make(scene(n, frames, fit=fit))
    setup = time.perf_counter() - t0
    s = sim.run()
    x = sim.arrays["x"]
    off = sim.lattice.surface_offsets[:, 2]
    L = float(np.max(x[:, 2] + off) - np.min(x[:, 2] - off))
    r = np.hypot(x[:, 0], x[:, 1])
    tag = " (fit_volume)" if fit else ""
    print(f"N = {n}{tag}: {sim.lattice.n_elements} elements, set-up {setup:.1f} s, "
          f"{s['steps']} steps in {s['wall_time_s']:.1f} s "
          f"({s['element_steps_per_s']:.3g} element-steps/s), "
          f"energy balance {100 * s['energy_balance_error']:.2f} %")
    print(f"  L_f = {1e3 * L:.3f} mm, R_max = {1e3 * (r.max() + sim.lattice.section_radius):.3f} "
          f"mm (max centre radius {1e3 * r.max():.3f} mm), volume "
          f"{sim.lattice.volume.sum() * 4 / (math.pi * 3.2e-3 ** 2 * 32.4e-3):.4f} of the bar")


if __name__ == "__main__":
    main()
