"""Plate impact with an impedance mismatch: bodies with their own material and resolution.

A flyer (body 1) strikes a target (body 0) in uniaxial strain (rollers on the side faces, the
spall plates of :mod:`impactdem.analysis.spall`). With the same wave speed c and thickness h in
both, 1D wave superposition gives the interface speed v_i = Z_f v0 / (Z_f + Z_t) (Z = rho c A,
the impedance) and, after separation at 2h/c, the target at 2 v_i and the flyer at 2 v_i - v0.
"""

from __future__ import annotations

import numpy as np

from .spall import plates


def mismatch_plates(law: str = "elastic", impedance: float = 1.0, target_refine: int = 1,
                    speed: float = 10.0, across: int = 6, end: float = 4e-6,
                    nu: float = 0.0, frames: int = 40) -> dict:
    """Scene dict: 3 mm flyer onto a 3 mm target, 1 mm wide, ``across`` elements across; the
    target has ``impedance`` x the flyer's density and modulus (same c) and a lattice
    ``target_refine`` x finer; ``speed`` [m/s]. nu = 0 makes the plates 1D. The 1D contact
    lasts 2h/c = 1.2 us; ``end`` [s] leaves time for the penalty contact, longer than that,
    to let go."""
    d = plates(width=1e-3, target=3e-3, flyer=3e-3, across=across, speed=speed, nu=nu,
               law=law, end=end, frames=frames)
    del d["failure"]
    R = d["lattice"]["section_radius"]
    target, flyer = d["body"]["parts"]
    if target_refine != 1:
        target["lattice"] = {"section_radius": R / target_refine}
        flyer["y0"] = target["height"] + (1.0 + 1.0 / target_refine) * R * 1.001
    if impedance != 1.0:
        target["material"] = {"density": 8000.0 * impedance,
                              "youngs_modulus": 200e9 * impedance}
    return d


def body_momenta(sim) -> dict:
    """Mass [kg] and mean axial velocity [m/s] of the target (0) and the flyer (1), total
    axial momentum [kg m/s]."""
    a, body = sim.arrays, sim.lattice.body
    m, v = a["mass"], a["v"]
    out = {"momentum": float((m * v[:, 1]).sum())}
    for b, name in ((0, "target"), (1, "flyer")):
        sel = body == b
        out[f"{name}_mass"] = float(m[sel].sum())
        out[f"{name}_velocity"] = float((m[sel] * v[sel, 1]).sum() / m[sel].sum())
    return out


def superposition(masses_ratio: float, speed: float) -> dict:
    """1D prediction with the target/flyer impedance ratio (= mass ratio at equal c and h):
    target and flyer speeds after separation [m/s] (impact along -y at ``speed``)."""
    vi = -speed / (1.0 + masses_ratio)
    return {"target_velocity": 2.0 * vi, "flyer_velocity": 2.0 * vi + speed,
            "interface_velocity": vi}


def kinetic_fraction(sim, speed: float) -> float:
    """Kinetic energy now over the flyer's initial kinetic energy."""
    a = sim.arrays
    flyer = sim.lattice.body == 1
    ke0 = 0.5 * a["mass"][flyer].sum() * speed ** 2
    return float(0.5 * np.sum(a["mass"][:, None] * a["v"] ** 2) / ke0)


def run_with_contact_times(sim) -> tuple[dict, float, float]:
    """Run ``sim``; returns (summary, first and last frame time [s] with contact potential)."""
    seen = []

    def frame(t, steps):
        if sim.arrays["energy"][8] > 0.0:  # contact_potential (interfaces.ENERGY_BUCKETS)
            seen.append(t)
    summary = sim.run(progress=frame)
    return summary, (min(seen) if seen else np.nan), (max(seen) if seen else np.nan)


def wave_speed(E: float, rho: float) -> float:
    """1D (nu = 0) wave speed sqrt(E / rho) [m/s]."""
    return float(np.sqrt(E / rho))
