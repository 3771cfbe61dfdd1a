"""Failure verification numbers for docs/validation.md §9 (issue 7).

1. Uniaxial tension with max-stress: nominal stress at the first break / sigma_t, where it
   broke, energy balance, per link law and space.
2. Smeared hoop cracking: radial expansion of an alumina-like disc, energy balance against the
   time step and the resolution.
3. Two-element impact: measured restitution against the requested one, at 10 and 30 steps per
   contact.

    python benchmarks/failure_checks.py
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import test_contact as tc  # noqa: E402
import test_failure as tf  # noqa: E402
from impactdem.analysis import scenes  # noqa: E402


def tension_table() -> None:
    print("| link law | space | first break: nominal / sigma_t | first breaks: distance to the "
          "nearest held face / H | energy balance (to 2x failure strain) |")
    print("|---|---|---|---|---|")
    for law, space in (("elastic", "plane-strain"), ("elastic", "axisymmetric"),
                       ("paper", "plane-strain"), ("mls-stress", "plane-strain"),
                       ("mls-stress", "axisymmetric")):
        sim = scenes.make(tf.tension(law, space))
        a = sim.arrays
        top = sim.lattice.faces["top"]
        edge = math.sqrt(3.0) / 2 * sim.lattice.section_radius
        rmax = a["X"][:, 0].max() + edge
        area = math.pi * rmax ** 2 if space == "axisymmetric" else \
            rmax - (a["X"][:, 0].min() - edge)
        sim.compute_forces()
        nominal = [0.0]
        while not (a["intact"] == 0).any():
            sim.advance(20, 0.5 * sim.dt_crit)
            nominal.append(-float(np.sum(a["f"][top, 1])) / area)
        brk = np.flatnonzero(a["intact"] == 0)
        zc = a["X"][a["links"][brk]][:, :, 1].mean(axis=1) / tf.H
        z = float(np.minimum(zc, 1.0 - zc).max())
        full = scenes.make(tf.tension(law, space)).run()
        print(f"| {law} | {space} | {max(nominal[:-1]) / tf.SIGMA_T:.3f} | {z:.2f} | "
              f"{100 * full['energy_balance_error']:.2f} % |")


def hoop_table() -> None:
    print("\n| K | safety factor | energy balance | rings cracked | fracture energy [J] |")
    print("|---|---|---|---|---|")
    st = 300e6
    for across in (8, 16):
        for sf in (0.5, 0.25, 0.1):
            data = {"name": "ring", "body": {"shape": "cylinder", "radius": 2e-3,
                                             "length": 1e-3},
                    "lattice": {"elements_across": across},
                    "material": {"model": "elastic", "density": 3900.0,
                                 "youngs_modulus": 370e9, "poisson_ratio": 0.22},
                    "link_law": {"model": "mls-stress"},
                    "failure": {"model": "max-stress", "tensile_strength": st,
                                "compressive_strength": 10 * st},
                    "time": {"end": 2e-6, "safety_factor": sf}, "output": {"frames": 20},
                    "health": {"energy_growth": 10.0}}
            sim = scenes.make(data)
            a = sim.arrays
            a["failure.strength"][:] = 1e20
            a["v"][:, 0] = 20.0 * a["X"][:, 0] / 2e-3
            s = sim.run()
            print(f"| {across} | {sf} | {100 * s['energy_balance_error']:.2f} % | "
                  f"{int(np.isfinite(a['hoop_time']).sum())}/{a['hoop_time'].size} | "
                  f"{s['energy']['fracture']:.3g} |")


def restitution_table() -> None:
    print("\n| requested e | steps per contact | measured e | energy balance |")
    print("|---|---|---|---|")
    for n in (10, 30):
        for e in (1.0, 0.9, 0.5, 0.2):
            d = tc.two_particles(e)
            d["contact"]["steps_per_contact"] = n
            sim = scenes.make(d)
            a = sim.arrays
            sim.compute_forces()
            dt = 0.5 * sim.dt_crit
            for _ in range(100000):
                sim.advance(1, dt)
                if a["v"][1, 1] > a["v"][0, 1] and \
                        np.linalg.norm(a["x"][1] - a["x"][0]) > 2 * tc.R:
                    break
            m = a["mass"]
            ke0 = 0.5 * 2 * m[0] * 4.0
            print(f"| {e} | {n} | {(a['v'][1, 1] - a['v'][0, 1]) / 4:.4f} | "
                  f"{100 * (sim.energies()['total'] - ke0) / ke0:.2f} % |")


if __name__ == "__main__":
    tension_table()
    hoop_table()
    restitution_table()
