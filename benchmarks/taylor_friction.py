"""Taylor bar with wall friction mu = 0, 0.1, 0.2 (issue 7, item 9): L_f and R_max.

The paper does not say which friction it used; this shows the sensitivity.

    python benchmarks/taylor_friction.py [--across 16]
"""

from __future__ import annotations

import argparse
import time

from impactdem.config import load_scene
from impactdem.engine import Simulation


def main(across: int) -> None:
    print(f"| mu | L_f [mm] | R_max centre + R [mm] | R_max surface [mm] | friction dissipation "
          f"[J] | energy balance | wall [s] |  (K = {across})")
    print("|---|---|---|---|---|---|---|")
    for mu in (0.0, 0.1, 0.2):
        t0 = time.perf_counter()
        sim = Simulation(load_scene("examples/taylor_bar.toml",
                                    [f"lattice.elements_across={across}",
                                     f"boundary.0.friction={mu}"]))
        s = sim.run()
        print(f"| {mu} | {1e3 * s['length_m']:.3f} | {1e3 * s['max_radius_m']:.3f} | "
              f"{1e3 * s['max_radius_surface_m']:.3f} | {s['energy']['friction']:.3g} | "
              f"{100 * s['energy_balance_error']:.3f} % | {time.perf_counter() - t0:.1f} |")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--across", type=int, default=16)
    main(ap.parse_args().across)
