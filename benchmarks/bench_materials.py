"""Johnson-Cook (plugin impactdem-johnson-cook) against J2 linear hardening on the Taylor bar:
element-steps per second of the whole step and ns per element of the stress kernel alone, as
ratios (docs/performance.md, "Materials"). Not a test.

    python benchmarks/bench_materials.py [K] [end_time_s] [repeat]

Both runs use the same lattice, link law (mls-stress), strain recovery and time step; only the
material differs (examples/taylor_bar.toml copper vs the plugin's taylor_bar_jc.toml OFHC
copper). The kernel timing replays the stress update at the state reached at the end of the
run (the plastically deformed bar), best of ``repeat``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from impactdem.config import load_scene
from impactdem.engine import Simulation
from impactdem.interfaces import resolve

ROOT = Path(__file__).resolve().parents[1]
SCENES = {"j2-linear-hardening": ROOT / "examples" / "taylor_bar.toml",
          "johnson-cook": ROOT / "plugins" / "impactdem-johnson-cook" / "examples" /
          "taylor_bar_jc.toml"}


def stress_kernel_ns(sim, repeat: int) -> float:
    prefix, kernel = next((p, k) for p, k in sim.kernels if k.phase == "stress")
    a = sim.arrays
    saved = {k: v.copy() for k, v in a.items()}
    args = [sim.dt if s == "dt" else 0.0 if s == "t" else a[resolve(prefix, s)]
            for s in kernel.args]
    kernel.function(*args)  # compile (the step module has its own compiled copy)
    best = float("inf")
    for _ in range(repeat):
        calls, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < 0.2:
            for k, v in saved.items():
                if k.startswith(prefix + "."):
                    a[k][...] = v
            kernel.function(*args)
            calls += 1
        best = min(best, (time.perf_counter() - t0) / calls)
    return 1e9 * best / sim.lattice.n_elements


def main(K: int = 8, end: float = 20e-6, repeat: int = 3) -> dict:
    out = {}
    for name, path in SCENES.items():
        rates = []
        for _ in range(repeat):
            sim = Simulation(load_scene(path, [f"lattice.elements_across={K}", f"time.end={end}",
                                               "output.frames=2"]))
            rates.append(sim.run()["element_steps_per_s"])
        out[name] = {"element_steps_per_s": max(rates), "stress_ns": stress_kernel_ns(sim, repeat),
                     "elements": sim.lattice.n_elements}
        print(f"{name:22s} {out[name]['element_steps_per_s'] / 1e6:6.3f} M element-steps/s, "
              f"stress kernel {out[name]['stress_ns']:6.1f} ns/element "
              f"({out[name]['elements']} rings)")
    jc, j2 = out["johnson-cook"], out["j2-linear-hardening"]
    print(f"ratio JC/J2: whole step {jc['element_steps_per_s'] / j2['element_steps_per_s']:.3f}, "
          f"stress kernel time {jc['stress_ns'] / j2['stress_ns']:.2f}")
    return out


if __name__ == "__main__":
    a = sys.argv[1:]
    main(int(a[0]) if a else 8, float(a[1]) if len(a) > 1 else 20e-6,
         int(a[2]) if len(a) > 2 else 3)
