"""Cold set-up of the default Taylor bar (empty kernel and numba caches: every kernel compiles)
with this session's kernels as they are and undone (the scalar J2 update and the strain gather
of commit 2bc423d, as in taylor_roundoff_s16.py), alternating in fresh processes.

    NUMBA_NUM_THREADS=1 python benchmarks/cold_start_s16.py [--repeat 2]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHILD = r"""
import sys, time
sys.path.insert(0, sys.argv[2])
t0 = time.perf_counter()
from impactdem.config import load_scene
from impactdem.engine import Simulation
if sys.argv[1] == "before":
    from bench_mode_h_s16 import LEGACY_apply_gradient
    from impactdem.models import materials
    from impactdem.models.plasticity import j2_hencky_stress_scalar
    from impactdem.models.strain import least_squares, mls
    materials.j2_hencky_stress = j2_hencky_stress_scalar
    mls.apply_gradient = least_squares.apply_gradient = LEGACY_apply_gradient
t1 = time.perf_counter()
sim = Simulation(load_scene(sys.argv[3]))
t2 = time.perf_counter()
sim.advance(1, sim.dt)
print(f"{t1 - t0:.2f} {t2 - t1:.2f} {time.perf_counter() - t2:.2f}")
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=2)
    opt = ap.parse_args()
    print(f"load average before: {os.getloadavg()}")
    for _ in range(opt.repeat):
        for variant in ("as is", "before"):
            with tempfile.TemporaryDirectory() as tmp:
                env = dict(os.environ, IMPACTDEM_CACHE_DIR=f"{tmp}/k", NUMBA_CACHE_DIR=f"{tmp}/n")
                out = subprocess.run([sys.executable, "-c", CHILD, variant.split()[0],
                                      str(ROOT / "benchmarks"),
                                      str(ROOT / "examples" / "taylor_bar.toml")],
                                     env=env, capture_output=True, text=True, check=True)
                imp, setup, step = (float(v) for v in out.stdout.split())
                print(f"  {variant:7s} import {imp:.2f} s + set-up {setup:.2f} s + first step "
                      f"{step:.2f} s = {imp + setup + step:.2f} s (cold)")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
