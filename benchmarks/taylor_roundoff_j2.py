"""The default Taylor bar run with the vectorised J2 update and with the scalar (libm) update
in its place, one after the other in one process: final positions, velocities, L_f and R_max.

    NUMBA_NUM_THREADS=1 python benchmarks/taylor_roundoff_j2.py [--across 16]
"""

from __future__ import annotations

import argparse
import os
import time
import tomllib
from pathlib import Path

import numpy as np

from impactdem.config import scene_from_dict
from impactdem.engine import Simulation
from impactdem.models import materials
from impactdem.models.j2_blocks import j2_hencky_stress
from impactdem.models.plasticity import j2_hencky_stress_scalar
from impactdem.plugins import get_plugins

ROOT = Path(__file__).resolve().parents[1]


def _run(kernel, across):
    materials.j2_hencky_stress = kernel  # what J2LinearHardening.stress_setup puts in its Kernel
    data = tomllib.loads((ROOT / "examples" / "taylor_bar.toml").read_text())
    if across:
        data["lattice"]["elements_across"] = across
    sim = Simulation(scene_from_dict(data, get_plugins().registry))
    t0 = time.perf_counter()
    summary = sim.run()
    wall = time.perf_counter() - t0
    a = sim.arrays
    return a["x"].copy(), a["v"].copy(), wall, summary


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--across", type=int, default=0, help="0: the example's own (16)")
    opt = ap.parse_args()
    print(f"load average before: {os.getloadavg()}")
    xv, vv, tv, sim = _run(j2_hencky_stress, opt.across)
    xs, vs, ts, sim_s = _run(j2_hencky_stress_scalar, opt.across)
    materials.j2_hencky_stress = j2_hencky_stress
    print(f"elements {xv.shape[0]}; wall: vectorised {tv:.1f} s, scalar {ts:.1f} s")
    print(f"max |x_vector - x_scalar| = {np.abs(xv - xs).max():.2e} m; "
          f"max |v_vector - v_scalar| = {np.abs(vv - vs).max():.2e} m/s")
    for name, s in (("vector", sim), ("scalar", sim_s)):
        obs = {k: v for k, v in s.items() if isinstance(v, float) and k not in ("dt", "dt_min")}
        print(f"  {name}: steps {s['steps']}, " + ", ".join(f"{k} {v:.12g}" for k, v in
                                                          obs.items()))
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
