"""The one-thread Mode H step of this tree against another checkout's, in one process on the same
arrays (issue 12: Mode H >= 1e7 element-steps/s per core).

The other checkout's package is copied to a temporary directory as ``impactdem_base`` (its
absolute imports renamed); its code generator renders the step of the same scene, importing its
own kernels, and both step modules (serial) run on the same arrays: the Taylor bar of
examples/taylor_bar.toml at ``--across`` columns, 3 us into the impact (``bench.plastic_taylor``).
Samples of ``--steps`` steps alternate between the two ``--samples`` times each, the state
restored before each, so a change of the host's load hits both alike; printed: the minimum and
median per element-step of each, the ratio of the minima and the median of the paired ratios,
and how far apart the positions are after 200 steps. Make the checkout with
``git worktree add /tmp/base <commit>``; pin to one CPU with ``taskset -c N`` (docs/performance.md,
"The host's two CPUs").

    NUMBA_NUM_THREADS=1 taskset -c 1 python benchmarks/bench_against_checkout.py --base /tmp/base
"""

from __future__ import annotations

import argparse
import re
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from impactdem.bench import import_source, plastic_taylor
from impactdem.engine import codegen


def base_package(checkout: Path, where: Path) -> None:
    """Copy ``checkout``/src/impactdem to ``where``/impactdem_base with its absolute imports
    renamed, and put ``where`` on sys.path."""
    dst = where / "impactdem_base"
    shutil.copytree(checkout / "src" / "impactdem", dst,
                    ignore=shutil.ignore_patterns("__pycache__"))
    pattern = re.compile(r"\b(from|import) impactdem([. ])")
    for path in dst.rglob("*.py"):
        path.write_text(pattern.sub(r"\1 impactdem_base\2", path.read_text()))
    sys.path.insert(0, str(where))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--base", type=Path, required=True, help="the other checkout's root")
    ap.add_argument("--across", type=int, default=24)
    ap.add_argument("--samples", type=int, default=40)
    ap.add_argument("--steps", type=int, default=10)
    opt = ap.parse_args()
    tmp = Path(tempfile.mkdtemp())
    base_package(opt.base, tmp)
    from impactdem_base.engine import codegen as base_codegen

    sim = plastic_taylor(opt.across)
    a, n = sim.arrays, sim.lattice.n_elements
    snapshot = {k: a[k].copy() for k in sim.state_names}
    modules = {"this tree": codegen.build(sim.kernels, sim.arg_names, dim=2, parallel=False)}
    source = base_codegen.render(sim.kernels, sim.arg_names, dim=2, parallel=False)
    modules[f"base {opt.base}"] = import_source(
        source.replace("from impactdem.", "from impactdem_base."), tmp, "base_step")

    def sample(module, steps):
        for k, v in snapshot.items():
            a[k][...] = v
        args = sim.args()
        module.run(2, sim.time, sim.dt, *args)
        t0 = time.perf_counter()
        module.run(steps, sim.time, sim.dt, *args)
        return (time.perf_counter() - t0) / (steps * n)

    x = {}
    for name, module in modules.items():
        try:
            sample(module, 200)
        except numba.core.errors.TypingError as err:
            raise SystemExit(f"{name}: its kernels do not take this tree's arrays (a link law's "
                             "arguments or table changed between the trees, as in session 19); "
                             "time the two in separate processes instead") from err
        x[name] = a["x"].copy()
    this, base = modules
    got = {name: [] for name in modules}
    for _ in range(opt.samples):
        for name, module in modules.items():
            got[name].append(sample(module, opt.steps))
    print(f"Taylor bar K = {opt.across}: {n} elements, one thread, {opt.samples} alternating "
          f"samples of {opt.steps} steps")
    for name, s in got.items():
        print(f"  {name:34s} min {1e9 * min(s):6.1f}  median {1e9 * np.median(s):6.1f} ns per "
              f"element-step ({1e-6 / min(s):.2f}e6 element-steps/s by the min)")
    paired = np.median(np.array(got[this]) / np.array(got[base]))
    print(f"  this tree / base: ratio of the minima {min(got[this]) / min(got[base]):.3f}, "
          f"median of the paired ratios {paired:.3f}")
    print(f"  positions after 200 steps differ by at most {np.abs(x[this] - x[base]).max():.3g} m")


if __name__ == "__main__":
    main()
