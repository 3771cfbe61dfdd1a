"""The measured numbers of docs/validation.md §13.16 (3D material updates):

    NUMBA_NUM_THREADS=1 python benchmarks/material_3d_checks.py

JC reduced to linear hardening against the built-in 3D J2 (driver and engine), the JC rate
factor and dt = 0 limit in 3D uniaxial stress, thermal softening, and J2 uniaxial yield.
Needs the plugin (pip install -e plugins/impactdem-johnson-cook). Seconds.
"""

from __future__ import annotations

import math

import attrs
import numpy as np
from impactdem_johnson_cook import JohnsonCook

from impactdem.analysis import scenes
from impactdem.models.materials import J2LinearHardening
from impactdem.testing.material3d import StressDriver3D, deformation_paths3, uniaxial_stress_path

COPPER = JohnsonCook(density=8960.0, youngs_modulus=124e9, poisson_ratio=0.34)
BASE = {"density": 8960.0, "youngs_modulus": 124e9, "poisson_ratio": 0.34}


def reduced_against_j2() -> None:
    jc = attrs.evolve(COPPER, n=1.0, C=0.0, taylor_quinney=0.0)
    j2 = J2LinearHardening(**BASE, yield_stress=jc.A, plastic_modulus=jc.B)
    for dt in (0.0, 1e-8):
        a, b = StressDriver3D(jc), StressDriver3D(j2)
        worst = 0.0
        for F in deformation_paths3(4, 0.3):
            a.step(F, dt)
            b.step(F, dt)
            worst = max(worst, float(np.abs(a.arrays["sigma"] - b.arrays["sigma"]).max()
                                     / np.abs(b.arrays["sigma"]).max()))
        print(f"JC (C = 0, n = 1, beta = 0) vs J2 3D, dt = {dt:g} s: max relative sigma "
              f"difference {worst:.2g}")


def quarter_bar(material: dict) -> dict:
    return {"name": "jc3d", "body": {"shape": "cylinder-3d", "radius": 3.2e-3,
                                     "length": 32.4e-3, "symmetry": ["x", "y"],
                                     "velocity": [0.0, 0.0, -227.0]},
            "lattice": {"model": "fcc", "elements_across": 4}, "material": material,
            "strain_recovery": {"model": "least-squares-3d"},
            "link_law": {"model": "mls-stress-3d"},
            "boundary": [{"model": "symmetry-plane", "axis": "x"},
                         {"model": "symmetry-plane", "axis": "y"},
                         {"model": "rigid-wall-3d", "axis": "z", "position": 0.0}],
            "time": {"end": 80e-6, "safety_factor": 0.5}, "output": {"frames": 1},
            "health": {"inversion": "off"}}


def engine_reduced_against_j2(steps: int = 400) -> None:
    jc = scenes.make(quarter_bar({"model": "johnson-cook", **BASE, "A": 90e6, "B": 292e6,
                                  "n": 1.0, "C": 0.0, "taylor_quinney": 0.0}))
    j2 = scenes.make(quarter_bar({"model": "j2-linear-hardening", **BASE,
                                  "yield_stress": 90e6, "plastic_modulus": 292e6}))
    dt = min(jc.dt, j2.dt)
    jc.advance(steps, dt)
    j2.advance(steps, dt)
    u = np.abs(j2.arrays["x"] - j2.arrays["X"]).max()
    print(f"quarter bar N = 4, {steps} steps ({1e6 * steps * dt:.1f} us): JC vs J2 positions "
          f"{np.abs(jc.arrays['x'] - j2.arrays['x']).max() / u:.2g} of the displacement")


def rate_factor() -> None:
    jc = attrs.evolve(COPPER, B=0.0, C=0.05, taylor_quinney=0.0)
    ey = jc.A / jc.youngs_modulus
    for rate in (1e2, 1e4, None):
        dt = 0.0 if rate is None else 6 * ey / 60 / rate
        r = uniaxial_stress_path(jc, 6 * ey, 60, dt=dt)
        expect = 1.0 if rate is None else 1.0 + jc.C * math.log(rate)
        err = float(np.abs(r["tau"][-10:] / (jc.A * expect) - 1).max())
        print(f"JC B = 0, C = 0.05, uniaxial stress at {'dt = 0' if rate is None else rate}"
              f"{'' if rate is None else ' 1/s'}: tau/A = {r['tau'][-1].mean() / jc.A:.7f} "
              f"(expected {expect:.7f}, error {err:.2g})")


def softening() -> None:
    hot = attrs.evolve(COPPER, B=0.0, C=0.0, taylor_quinney=0.9)
    r = uniaxial_stress_path(hot, 0.3, 200)
    T = r["temperature"]
    ts = (T[-2] - hot.room_temperature) / (hot.melting_temperature - hot.room_temperature)
    err = float(np.abs(r["tau"][-1] / (hot.A * (1 - ts ** hot.m)) - 1).max())
    print(f"JC heating beta 0.9 to 30 %: T rise {T[-1].mean() - hot.room_temperature:.2f} K, "
          f"tau/A = {r['tau'][-1].mean() / hot.A:.5f}, error against A (1 - T*^m) {err:.2g}")


def j2_yield() -> None:
    m = J2LinearHardening.conformance_examples()[1]
    r = uniaxial_stress_path(m, 5 * m.yield_stress / m.youngs_modulus, 100)
    fl = r["eps_p"] > 0
    err = float((np.abs(r["tau"][fl] - r["flow"][fl]) / r["flow"][fl]).max())
    print(f"J2 copper uniaxial stress in 3D: max |tau - (sigma_y + H eps_p)| / flow = {err:.2g}")


if __name__ == "__main__":
    reduced_against_j2()
    engine_reduced_against_j2()
    rate_factor()
    softening()
    j2_yield()
