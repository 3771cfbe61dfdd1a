"""What a failure model costs when nothing breaks: the Taylor bar (Mode H, K = 16) and a 1e5-link
elastic block, each step timed without a failure model and with ``max-stress`` at strengths
nothing reaches (mask in the link loop, the per-link force record, the failure pass every step).

    python benchmarks/bench_failure_overhead.py
"""

from __future__ import annotations

import time

from impactdem.analysis import scenes
from impactdem.bench import bench_simulation
from impactdem.config import load_scene
from impactdem.engine import Simulation

NEVER = {"model": "max-stress", "tensile_strength": 1e15, "compressive_strength": 1e16}


def per_step(sim, steps: int = 50, repeat: int = 5) -> float:
    """Best seconds per step of the compiled chunk (no output, no dt adaptation)."""
    sim.compute_forces()
    sim.advance(5, 1e-12)
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        sim.advance(steps, 1e-12)
        best = min(best, (time.perf_counter() - t0) / steps)
    return best


def main() -> None:
    plain = Simulation(load_scene("examples/taylor_bar.toml"))
    with_failure = Simulation(load_scene("examples/taylor_bar.toml",
                                         [f"failure.{k}={v!r}".replace("'", '"')
                                          for k, v in NEVER.items()]))
    a, b = per_step(plain), per_step(with_failure)
    n = plain.lattice.n_elements
    print(f"Taylor bar K=16 ({n} rings, mls-stress): {n / a:.3g} element-steps/s without "
          f"failure, {n / b:.3g} with max-stress (nothing breaks): cost x{b / a:.2f}")
    block = bench_simulation(100_000)
    data = {"body": {"shape": "rectangle", "width": 0.1, "height": 0.1},
            "lattice": {"elements_across": block.lattice.faces["bottom"].size},
            "link_law": {"model": "elastic"},
            "material": {"model": "elastic", "density": 7800.0, "youngs_modulus": 200e9,
                         "poisson_ratio": 0.2},
            "failure": NEVER, "time": {"end": 1e-6}}
    block_f = scenes.make(data)
    a, b = per_step(block), per_step(block_f)
    n = block.lattice.n_elements
    print(f"elastic block ({n} elements, {block.lattice.n_links} links): {n / a:.3g} "
          f"element-steps/s without failure, {n / b:.3g} with max-stress: cost x{b / a:.2f}")


if __name__ == "__main__":
    main()
