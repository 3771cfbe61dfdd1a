"""Quasi-static uniaxial compression of a short cylinder: the apparent yield stress.

Bottom face fixed in z (free to slide radially), top face driven down slowly, free lateral
surface: uniaxial stress. The axial force is the internal force on the driven face (which the
constraint balances), the true stress is that force over the current mean cross-section
V/L (V = sum V0_i det F_i, L the length between the end faces), and the logarithmic strain is
taken between two element rows at 1/4 and 3/4 of the length (away from the end cells), so the same
measurement serves
every formulation.
"""

from __future__ import annotations

import numpy as np

from . import scenes

COPPER = {"model": "j2-linear-hardening", "density": 8930.0, "youngs_modulus": 117e9,
          "poisson_ratio": 0.35, "yield_stress": 400e6, "tangent_modulus": 100e6}


def compression(link_law: str, material: dict = COPPER, strain_max: float = 0.01,
                across: int = 5, aspect: float = 1.0, loading_waves: float = 60.0,
                axisymmetric: bool = True) -> dict:
    E, rho = material["youngs_modulus"], material["density"]
    c0 = np.sqrt(E / rho)
    radius = 1e-3
    length = 2 * aspect * radius
    T = loading_waves * length / c0
    v = strain_max * length / T
    if axisymmetric:
        body = {"shape": "cylinder", "radius": radius, "length": length}
    else:
        body = {"shape": "rectangle", "width": radius, "height": length}
    data = {
        "name": "uniaxial", "body": body,
        "lattice": {"model": "hexagonal", "elements_across": across},
        "material": material, "link_law": {"model": link_law}, "allow_unstable": True,
        "boundary": [{"model": "fixed", "face": "bottom", "components": ["z" if axisymmetric
                                                                          else "y"]},
                     {"model": "velocity", "face": "top", "velocity": [0.0, -v],
                      "components": ["z" if axisymmetric else "y"], "ramp_time": 0.1 * T}],
        "time": {"end": T}, "output": {"frames": 40},
    }
    if axisymmetric and link_law != "mls-stress":
        data["strain_recovery"] = {"model": "least-squares"}
    sim = scenes.make(data)
    a = sim.arrays
    top = sim.lattice.faces["top"]
    z0 = a["X"][:, 1]
    lo = np.flatnonzero(np.isclose(z0, z0[np.argmin(np.abs(z0 - 0.25 * z0.max()))]))
    hi = np.flatnonzero(np.isclose(z0, z0[np.argmin(np.abs(z0 - 0.75 * z0.max()))]))
    L0 = z0[hi].mean() - z0[lo].mean()
    sim.compute_forces()
    strains, stresses = [], []
    steps = max(1, int(np.ceil(T / 200 / sim.dt)))
    dt = T / 200 / steps
    for _ in range(200):
        sim.advance(steps, dt)
        L = a["x"][hi, 1].mean() - a["x"][lo, 1].mean()
        J = np.linalg.det(a["F"]) if "F" in a else np.ones(len(a["mass"]))
        V = float(np.sum(a["volume"] * J))
        off = sim.lattice.surface_offset
        length = float(np.max(a["x"][:, 1] + off) - np.min(a["x"][:, 1] - off))
        stresses.append(float(np.sum(a["f"][top, 1])) / (V / length))
        strains.append(-np.log(L / L0))
    strains, stresses = np.asarray(strains), np.asarray(stresses)
    return {"strain": strains, "stress": stresses, "E": E, "material": material}


def apparent_yield(result: dict, at: float = 3.0) -> dict:
    """Stress at ``at`` x the yield strain against the bilinear uniaxial curve."""
    mat = result["material"]
    E, sy, Et = mat["youngs_modulus"], mat["yield_stress"], mat.get("tangent_modulus", 0.0)
    eps = at * sy / E
    s = float(np.interp(eps, result["strain"], result["stress"]))
    expected = sy + Et * (eps - sy / E)
    # slope in the elastic range (first half of the yield strain) gives the apparent modulus
    mask = result["strain"] < 0.5 * sy / E
    modulus = float(np.polyfit(result["strain"][mask], result["stress"][mask], 1)[0]) \
        if mask.sum() > 3 else float("nan")
    return {"stress_at": s, "expected": expected, "error": s / expected - 1.0,
            "modulus": modulus, "modulus_error": modulus / E - 1.0}
