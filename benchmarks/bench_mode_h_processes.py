"""The one-thread Mode H step of this tree against another checkout's, in alternating processes
(issue 12: Mode H >= 1e7 element-steps/s per core).

``bench_against_checkout.py`` runs both trees in one process on the same arrays, which needs
the same kernel arguments; when a change alters them (session 19: the link laws read X0 from
their tables), this one times each tree in its own process (PYTHONPATH=<tree>/src), the trees
alternating ``--rounds`` times: the Taylor bar of examples/taylor_bar.toml at ``--across``
columns, 3 us into the impact (``bench.plastic_taylor``), ``--samples`` samples of 10 steps
each, the state restored before each; printed per process: the minimum and the median
ns per element-step. Pin to one CPU with ``taskset -c N``.

    NUMBA_NUM_THREADS=1 taskset -c 1 python benchmarks/bench_mode_h_processes.py --base /tmp/base
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def child(across: int, samples: int) -> None:
    from impactdem.bench import plastic_taylor

    sim = plastic_taylor(across)
    a, n = sim.arrays, sim.lattice.n_elements
    snapshot = {k: a[k].copy() for k in sim.state_names}
    got = []
    for _ in range(samples):
        for k, v in snapshot.items():
            a[k][...] = v
        args = sim.args()
        sim.module.run(2, sim.time, sim.dt, *args)
        t0 = time.perf_counter()
        sim.module.run(10, sim.time, sim.dt, *args)
        got.append((time.perf_counter() - t0) / (10 * n))
    print(f"min {1e9 * min(got):6.1f}  median {1e9 * np.median(got):6.1f} ns per element-step "
          f"({1e-6 / min(got):.2f}e6 element-steps/s by the min)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--base", type=Path, help="the other checkout's root")
    ap.add_argument("--across", type=int, default=24)
    ap.add_argument("--samples", type=int, default=40)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    opt = ap.parse_args()
    if opt.child:
        child(opt.across, opt.samples)
        return
    print(f"Taylor bar K = {opt.across}, one thread, {opt.samples} samples of 10 steps per "
          f"process; load average before {os.getloadavg()}")
    trees = {"this tree": ROOT, f"base {opt.base}": opt.base}
    for r in range(opt.rounds):
        for name, tree in trees.items():
            env = dict(os.environ, PYTHONPATH=str(tree / "src"))
            out = subprocess.run([sys.executable, __file__, "--child", "--across",
                                  str(opt.across), "--samples", str(opt.samples)],
                                 env=env, capture_output=True, text=True, check=True)
            print(f"  round {r + 1} {name:30s} {out.stdout.strip()}")
    print(f"load average after {os.getloadavg()}")


if __name__ == "__main__":
    main()
