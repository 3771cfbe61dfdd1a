"""Cold compile and warm start of a scene (issue 12): import + set-up + first step.

Each measurement runs in a fresh process. "cold": empty kernel cache (IMPACTDEM_CACHE_DIR) and
empty numba cache (NUMBA_CACHE_DIR), so every kernel compiles; "warm": the same directories
again, so the step module and every kernel load from the cache. Printed per phase: import of
impactdem (engine, config, plugins), the Simulation set-up (lattice, models, step module load or
compile, the first power iteration for dt), and the first compiled step. The warm starts
alternate between three environments, so the savings are measured in the same run:

- as is (engine/numba_start.py loads SciPy's cython_blas alone, engine/threads.py sets
  ``OPENBLAS_THREAD_TIMEOUT=4`` before SciPy's OpenBLAS loads);
- "before": ``IMPACTDEM_NO_BLAS_PRELOAD=1 OPENBLAS_THREAD_TIMEOUT=28`` (OpenBLAS's default):
  numba imports scipy.linalg itself and both OpenBLAS copies spin their threads at load;
- "timeout from the start": ``OPENBLAS_THREAD_TIMEOUT=4`` set before numpy loads too (what one
  line at the top of ``impactdem/__init__.py`` would do for the ``impactdem`` command).

    python benchmarks/bench_startup.py [--scene examples/taylor_bar.toml] [--threads 1 2]
        [--warm 5]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
from impactdem.config import load_scene
from impactdem.engine import Simulation
t1 = time.perf_counter()
sim = Simulation(load_scene(sys.argv[1]))
t2 = time.perf_counter()
sim.module.run(1, 0.0, sim.dt, *sim.args())
t3 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "setup": t2 - t1, "first_step": t3 - t2,
                  "parallel": bool(sim.module.PARALLEL), "elements": sim.lattice.n_elements}))
"""


#: the warm-start environments compared (added to the caller's environment)
VARIANTS = {"as is": {},
            "before (no preload, timeout 28)": {"IMPACTDEM_NO_BLAS_PRELOAD": "1",
                                                "OPENBLAS_THREAD_TIMEOUT": "28"},
            "timeout from the start": {"OPENBLAS_THREAD_TIMEOUT": "4"}}


def measure(scene: str, threads: int, cache: Path, extra: dict | None = None) -> dict:
    env = dict(os.environ, IMPACTDEM_CACHE_DIR=str(cache / "kernels"),
               NUMBA_CACHE_DIR=str(cache / "numba"), NUMBA_NUM_THREADS=str(threads))
    env.pop("IMPACTDEM_NO_BLAS_PRELOAD", None)
    env.update(extra or {})
    out = subprocess.run([sys.executable, "-c", CHILD, scene], env=env, check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", default=str(Path(__file__).resolve().parents[1] / "examples"
                                           / "taylor_bar.toml"))
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--warm", type=int, default=3, help="warm starts (best of)")
    opt = ap.parse_args()
    print(f"load average: {os.getloadavg()}")
    for threads in opt.threads:
        with tempfile.TemporaryDirectory() as tmp:
            cold = measure(opt.scene, threads, Path(tmp))
            warm = {name: [] for name in VARIANTS}
            for _ in range(opt.warm):
                for name, extra in VARIANTS.items():
                    warm[name].append(measure(opt.scene, threads, Path(tmp), extra))
        mod = "parallel" if cold["parallel"] else "serial"
        print(f"{Path(opt.scene).name}, {cold['elements']} elements, NUMBA_NUM_THREADS="
              f"{threads} ({mod} step module); warm: best of {opt.warm}")
        rows = [("cold", [cold])] + [(f"warm, {name}", runs) for name, runs in warm.items()]
        for name, runs in rows:
            r = min(runs, key=lambda w: w["import"] + w["setup"] + w["first_step"])
            total = r["import"] + r["setup"] + r["first_step"]
            print(f"  {name:38s} import {r['import']:.2f} s + set-up {r['setup']:.2f} s + "
                  f"first step {r['first_step']:.2f} s = {total:.2f} s")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
