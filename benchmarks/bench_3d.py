"""Element-steps per second of 3D scenes (issue 13): a free FCC box, elastic, one thread.

    NUMBA_NUM_THREADS=1 python benchmarks/bench_3d.py [--steps-per-mm 6]

For each 3D link law: set-up time (lattice, operator, compilation, dt calibration), then the
compiled step (velocity Verlet + all kernels) timed over 3 repeats of 100 steps after a warm
call; reports the best repeat. The 2D mls-stress step on an axisymmetric bar of similar element
count is timed in the same process as the reference ratio.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from impactdem.analysis import scenes, three_d


def time_steps(sim, steps: int = 100, repeats: int = 3) -> float:
    """Best element-steps/s over ``repeats`` calls of ``steps`` compiled steps."""
    rng = np.random.default_rng(0)
    sim.arrays["v"][:] = rng.standard_normal(sim.arrays["v"].shape) * 1e-3
    sim.module.run(2, 0.0, sim.dt, *sim.args())
    best = 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        sim.module.run(steps, 0.0, sim.dt, *sim.args())
        best = max(best, steps * sim.lattice.n_elements / (time.perf_counter() - t0))
    return best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps-per-mm", type=int, default=6)
    args = ap.parse_args()
    rows = []
    for law in ("paper-3d", "mls-stress-3d"):
        t0 = time.perf_counter()
        sim = scenes.make(three_d.box_scene(law, 0.2 if law == "paper-3d" else 0.35,
                                            (4, 4, 8), steps_per_mm=args.steps_per_mm))
        setup = time.perf_counter() - t0
        rate = time_steps(sim)
        rows.append((law, sim.lattice.n_elements, sim.lattice.n_links, setup, rate))
    ref = scenes.make({
        "name": "bar2d", "body": {"shape": "cylinder", "radius": 3.2e-3, "length": 32.4e-3},
        "lattice": {"model": "hexagonal", "elements_across": 64},
        "material": dict(scenes.ELASTIC, poisson_ratio=0.35),
        "link_law": {"model": "mls-stress"}, "time": {"end": 1e-6}, "output": {"frames": 1}})
    ref_rate = time_steps(ref)
    print("| link law | elements | links | set-up [s] | element-steps/s | / 2D mls-stress |")
    print("|---|---|---|---|---|---|")
    for law, n, m, setup, rate in rows:
        print(f"| {law} | {n:,} | {m:,} | {setup:.2f} | {rate:.3g} | {rate / ref_rate:.2f} |")
    print(f"| 2D mls-stress (axisymmetric bar, reference) | {ref.lattice.n_elements:,} | "
          f"{ref.lattice.n_links:,} | - | {ref_rate:.3g} | 1 |")


if __name__ == "__main__":
    main()
