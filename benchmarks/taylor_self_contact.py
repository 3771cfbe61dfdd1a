"""Contact inside one body in large plastic flow: the copper Taylor bar with and without
element contact, at 227 and 350 m/s, for several ``contact.neighbour_range`` (docs/validation.md
§9.7). Printed: R_max (centre + R and reconstructed surface), inverted lattice triangles and the
time of the first (health.inversion = warn, so every run goes to the end), energy balance.

    python benchmarks/taylor_self_contact.py [--across 8] [--ranges 1.0 0.5 0.25]
"""

from __future__ import annotations

import argparse
import time
import tomllib
from pathlib import Path

from impactdem.analysis import scenes

SCENE = Path(__file__).resolve().parents[1] / "examples" / "taylor_bar.toml"


def run(across: int, speed: float, neighbour_range: float | None) -> dict:
    data = tomllib.loads(SCENE.read_text())
    data["lattice"]["elements_across"] = across
    data["initial"]["velocity"] = [0.0, -speed]
    data.setdefault("health", {})["inversion"] = "warn"
    if neighbour_range is not None:
        data["contact"] = {"model": "coulomb", "neighbour_range": neighbour_range}
    t0 = time.perf_counter()
    s = scenes.make(data).run()
    s["wall_s"] = time.perf_counter() - t0
    return s


def main(across: int, ranges: list[float]) -> None:
    print("| speed [m/s] | contact | R_max centre + R [mm] | R_max surface [mm] | inverted "
          "triangles | first inversion [us] | balance | wall [s] |")
    print("|---|---|---|---|---|---|---|---|")
    for speed in (227.0, 350.0):
        for rng in (None, *ranges):
            s = run(across, speed, rng)
            label = "none" if rng is None else f"coulomb, neighbour_range {rng:g}"
            print(f"| {speed:g} | {label} | {1e3 * s['max_radius_m']:.2f} | "
                  f"{1e3 * s['max_radius_surface_m']:.2f} | {s['inverted_triangles']} | "
                  f"{1e6 * s['first_inversion_s']:.0f} | "
                  f"{100 * s['energy_balance_error']:.3f} % | {s['wall_s']:.0f} |", flush=True)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--across", type=int, default=8)
    ap.add_argument("--ranges", type=float, nargs="+", default=[1.0, 0.5, 0.25])
    args = ap.parse_args()
    main(args.across, args.ranges)
