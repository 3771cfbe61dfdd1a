"""Cold and warm set-up with the step compiled by the child process against in-process
(engine/compile_child.py; docs/performance.md, "The same machine code in every run").

Each sample is a fresh process that sets up the default Taylor bar (examples/taylor_bar.toml)
and takes 200 steps; "cold" gives it an empty step-module directory (the package's kernels stay
in numba's cache, as after any change of a scene's models), "warm" reuses the directory of the
cold run before it. The two ways alternate, ``--repeat`` times each. The wall time of the whole
process is printed, and whether the positions after them agree, for each way, bit for bit
with a warm run's.

    NUMBA_NUM_THREADS=1 python benchmarks/bench_compile_child.py [--repeat 2]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CHILD = r"""
import sys
import numpy as np
from impactdem.config import load_scene
from impactdem.engine import Simulation
sim = Simulation(load_scene(sys.argv[1]))
sim.advance(200, sim.dt)
np.save(sys.argv[2], sim.arrays["x"])
"""


def _sample(steps_dir: Path, out: Path, in_process: bool) -> float:
    env = dict(os.environ, IMPACTDEM_CACHE_DIR=str(steps_dir))
    env.pop("IMPACTDEM_COMPILE_IN_PROCESS", None)
    if in_process:
        env["IMPACTDEM_COMPILE_IN_PROCESS"] = "1"
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", CHILD, str(ROOT / "examples" / "taylor_bar.toml"),
                    str(out)], env=env, check=True)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=2)
    opt = ap.parse_args()
    print(f"load average before: {os.getloadavg()}")
    times = {(way, kind): [] for way in ("child", "in-process") for kind in ("cold", "warm")}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        _sample(tmp / "prime", tmp / "prime.npy", False)  # the package kernels in numba's cache
        for r in range(opt.repeat):
            for way in ("child", "in-process"):
                d = tmp / f"{way}{r}"
                times[(way, "cold")].append(_sample(d, tmp / f"{way}_cold.npy",
                                                    way == "in-process"))
                times[(way, "warm")].append(_sample(d, tmp / f"{way}_warm.npy",
                                                    way == "in-process"))
        same = {way: bool(np.array_equal(np.load(tmp / f"{way}_cold.npy"),
                                         np.load(tmp / f"{way}_warm.npy")))
                for way in ("child", "in-process")}
    for (way, kind), t in times.items():
        print(f"  {way:10s} {kind}: " + ", ".join(f"{s:.2f}" for s in t) + " s (whole process)")
    for way, eq in same.items():
        print(f"  {way:10s}: positions of the cold run {'equals' if eq else 'DIFFERS FROM'} "
              "the warm run's bit for bit")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
