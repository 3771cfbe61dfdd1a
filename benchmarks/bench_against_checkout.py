"""The one-thread Mode H step of this tree against another checkout's, in alternating processes
pinned to one CPU (issue 12: Mode H >= 1e7 element-steps/s per core).

Each process sets up the Taylor bar of examples/taylor_bar.toml at ``--across`` columns, steps
3 us into the impact (``bench.plastic_taylor``), and times ``--samples`` samples of ``--steps``
steps of the serial step module from that state; it prints the minimum and the median. The
processes alternate between the two trees ``--rounds`` times, the other tree's ``src`` put first
on PYTHONPATH (make one with ``git worktree add /tmp/base <commit>``). On a shared machine, pin
to the quieter CPU (``--cpu``; docs/performance.md, "The host's two CPUs").

    python benchmarks/bench_against_checkout.py --base /tmp/base [--cpu 1] [--rounds 3]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CHILD = r"""
import sys, time
import numpy as np
from impactdem.bench import plastic_taylor
across, samples, steps = (int(a) for a in sys.argv[1:4])
sim = plastic_taylor(across)
a, n = sim.arrays, sim.lattice.n_elements
snapshot = {k: a[k].copy() for k in sim.state_names}
def sample():
    for k, v in snapshot.items():
        a[k][...] = v
    args = sim.args()
    sim.module.run(2, sim.time, sim.dt, *args)
    t0 = time.perf_counter()
    sim.module.run(steps, sim.time, sim.dt, *args)
    return (time.perf_counter() - t0) / (steps * n)
print(" ".join(repr(sample()) for _ in range(samples)))
"""


def _run(src: Path, opt) -> list[float]:
    env = dict(os.environ, NUMBA_NUM_THREADS="1", IMPACTDEM_THREADS="1",
               PYTHONPATH=os.pathsep.join([str(src), os.environ.get("PYTHONPATH", "")]))
    cmd = [sys.executable, "-c", CHILD, str(opt.across), str(opt.samples), str(opt.steps)]
    if opt.cpu is not None:
        cmd = ["taskset", "-c", str(opt.cpu), *cmd]
    out = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True).stdout
    return [float(s) for s in out.split()]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--base", type=Path, required=True, help="the other checkout's root")
    ap.add_argument("--cpu", type=int, default=None, help="pin every process to this CPU")
    ap.add_argument("--across", type=int, default=24)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--samples", type=int, default=25)
    ap.add_argument("--steps", type=int, default=20)
    opt = ap.parse_args()
    trees = {"this tree": ROOT / "src", f"base {opt.base}": opt.base / "src"}
    print(f"load average before: {os.getloadavg()}")
    got = {name: [] for name in trees}
    for r in range(opt.rounds):
        for name, src in trees.items():
            s = _run(src, opt)
            got[name].append((min(s), float(np.median(s))))
            print(f"  round {r + 1} {name:30s} min {1e9 * min(s):6.1f}  median "
                  f"{1e9 * np.median(s):6.1f} ns per element-step", flush=True)
    for name, rows in got.items():
        lo = min(m for m, _ in rows)
        med = float(np.median([m for _, m in rows]))
        print(f"{name:30s} best min {1e9 * lo:6.1f} ns ({1e-6 / lo:.2f}e6 element-steps/s), "
              f"median of the round medians {1e9 * med:6.1f} ns ({1e-6 / med:.2f}e6/s)")
    this, base = (np.median([m for _, m in got[k]]) for k in trees)
    print(f"this tree / base (median of the round medians): {this / base:.3f}")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
