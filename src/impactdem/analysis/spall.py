"""Plate impact spall (plane strain): a flyer plate onto a target plate of the same material,
rollers on the side faces (no lateral motion: uniaxial strain), contact between the plates.

1D wave superposition (acoustic, equal impedances): the impact sends compressive pulses of
amplitude rho c v / 2 (c the P-wave speed sqrt((lambda + 2 mu) / rho), v the impact speed) into
both plates; the flyer's free back face turns its pulse into a release that follows the target's
compressive front at 2 h_f / c. The release reflected as tension from the target's free back face
meets the tail of the incident pulse at ``h_f`` from the back face at ``(h_t + h_f) / c`` after
impact: the net stress there jumps to tension rho c v / 2, so if sigma_t is below it the target
spalls on that plane at that time (``spall_prediction``).

The flyer is shifted by one lattice column against the target and starts 1.001 R above it, so
that every column of the target's top row faces a flyer element 2.001 R away: the interface is
the lattice continued (no gaps between the plates' zig-zag end rows).
"""

from __future__ import annotations

import math

import numpy as np


def plates(width: float = 1e-3, target: float = 6e-3, flyer: float = 2e-3,
           across: int = 12, speed: float = 20.0, tensile_strength: float = 200e6,
           E: float = 200e9, nu: float = 0.2, rho: float = 8000.0, law: str = "elastic",
           end: float = 3e-6, frames: int = 30) -> dict:
    """Scene dict: target plate [0, width] x [0, target], flyer plate above it moving down at
    ``speed`` [m/s]; lengths [m] (the plate thicknesses are rounded to whole 2R lattice rows,
    so the end rows lie on the faces), strength [Pa]."""
    R = width / (across * math.sqrt(3.0))
    col = math.sqrt(3.0) * R
    target = round(target / (2 * R)) * 2 * R
    flyer = round(flyer / (2 * R)) * 2 * R
    parts = [{"name": "target", "shape": "rectangle", "width": width, "height": target},
             {"name": "flyer", "shape": "rectangle", "width": width - col, "height": flyer,
              "x0": col, "y0": target + 1.001 * R, "velocity": [0.0, -speed]}]
    rollers = [{"model": "velocity", "face": f"{b}.{s}", "velocity": [0.0, 0.0],
                "components": ["x"]} for b in ("target", "flyer") for s in ("left", "right")]
    return {"name": "spall", "body": {"shape": "bodies", "parts": parts},
            "lattice": {"section_radius": R},
            "material": {"model": "elastic", "density": rho, "youngs_modulus": E,
                         "poisson_ratio": nu},
            "link_law": {"model": law},
            "failure": {"model": "max-stress", "tensile_strength": tensile_strength,
                        "compressive_strength": 10 * tensile_strength},
            "contact": {"model": "coulomb"},
            "boundary": rollers, "time": {"end": end}, "output": {"frames": frames}}


def spall_prediction(target: float, flyer: float, E: float, nu: float, rho: float,
                     speed: float) -> dict:
    """1D superposition: spall plane height above the target's back face [m], time after
    impact [s], and the tensile stress there [Pa]."""
    lam = E * nu / ((1 + nu) * (1 - 2 * nu))
    mu = E / (2 * (1 + nu))
    c = math.sqrt((lam + 2 * mu) / rho)
    return {"height": flyer, "time": (target + flyer) / c, "stress": 0.5 * rho * c * speed,
            "wave_speed": c}


def first_spall(sim) -> dict:
    """Run ``sim`` (a :func:`plates` scene) to its end; the first break in the target: time
    [s] (after the first contact force), mean height of the links broken within 2 steps of it
    [m], their spread, the number of target links broken at the end and their mean height."""
    a, lat = sim.arrays, sim.lattice
    links = lat.links
    target = np.all(lat.body[links] == 0, axis=1)
    sim.compute_forces()
    dt = sim.dt
    t_impact = None
    while sim.time < sim.scene.time.end:
        sim.advance(1, dt)
        if t_impact is None and a["energy"][0] != 0.0 and _contact_force(sim) > 0.0:
            t_impact = sim.time - dt
    broken = np.flatnonzero(target & (a["intact"] == 0))
    if broken.size == 0:
        raise RuntimeError("the target did not spall")
    bt = a["break_time"][broken]
    first = broken[bt <= bt.min() + 2.5 * dt]
    y = 0.5 * (a["X"][links[first, 0], 1] + a["X"][links[first, 1], 1])
    y_all = 0.5 * (a["X"][links[broken, 0], 1] + a["X"][links[broken, 1], 1])
    return {"time": float(bt.min()) - (t_impact or 0.0), "impact": t_impact,
            "height": float(y.mean()), "spread": float(y.max() - y.min()),
            "count": int(broken.size), "height_all": float(y_all.mean())}


def _contact_force(sim) -> float:
    """Contact potential [J] as the sign of contact (> 0 while the plates press)."""
    e = sim.energies()
    return float(e.get("contact_potential", 0.0))
