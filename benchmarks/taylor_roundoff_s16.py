"""The default Taylor bar run as it is and with this session's kernels undone (the scalar libm
J2 update, plasticity.j2_hencky_stress_scalar, and the strain gather of commit 2bc423d,
bench_mode_h_s16.LEGACY_apply_gradient), one after the other in one process: final positions,
velocities, L_f and R_max.

    NUMBA_NUM_THREADS=1 python benchmarks/taylor_roundoff_s16.py [--across 16]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_mode_h_s16 import LEGACY_apply_gradient  # noqa: E402

from impactdem.config import scene_from_dict  # noqa: E402
from impactdem.engine import Simulation  # noqa: E402
from impactdem.models import materials  # noqa: E402
from impactdem.models.j2_blocks import j2_hencky_stress  # noqa: E402
from impactdem.models.plasticity import j2_hencky_stress_scalar  # noqa: E402
from impactdem.models.strain import least_squares, mls, operator  # noqa: E402
from impactdem.plugins import get_plugins  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _run(kernel, gather, across):
    materials.j2_hencky_stress = kernel  # what J2LinearHardening.stress_setup puts in its Kernel
    mls.apply_gradient = least_squares.apply_gradient = gather  # the strain models' Kernel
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
    xv, vv, tv, sim = _run(j2_hencky_stress, operator.apply_gradient, opt.across)
    xs, vs, ts, sim_s = _run(j2_hencky_stress_scalar, LEGACY_apply_gradient, opt.across)
    materials.j2_hencky_stress = j2_hencky_stress
    mls.apply_gradient = least_squares.apply_gradient = operator.apply_gradient
    print(f"elements {xv.shape[0]}; wall: as is {tv:.1f} s, before {ts:.1f} s")
    print(f"max |x_as_is - x_before| = {np.abs(xv - xs).max():.2e} m; "
          f"max |v_as_is - v_before| = {np.abs(vv - vs).max():.2e} m/s")
    for name, s in (("as is", sim), ("before", sim_s)):
        obs = {k: v for k, v in s.items() if isinstance(v, float) and k not in ("dt", "dt_min")}
        print(f"  {name}: steps {s['steps']}, " + ", ".join(f"{k} {v:.12g}" for k, v in
                                                          obs.items()))
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
