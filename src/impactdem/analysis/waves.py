"""Long-wave P and S speeds measured from arrival times in a plane-strain strip.

The strip runs along x (across the lattice columns). The left face is driven with a velocity
ramp of duration ``ramp`` (long compared with the lattice spacing, so the pulse is a long wave);
the top and bottom faces are constrained in the direction normal to the polarisation (P: rollers,
v_y = 0, a uniaxial-strain strip; S: v_x = 0, which supplies the shear traction of a plane S wave).
The arrival of the half-plateau at two columns gives c = dx / dt.
"""

from __future__ import annotations

import numpy as np

from . import scenes


def strip_scene(link_law: str, nu: float, polarization: str, *, columns: int = 120, rows: int = 4,
                ramp_spacings: float = 12.0, strain=None) -> tuple[dict, float]:
    mat = dict(scenes.ELASTIC, poisson_ratio=nu)
    E, rho = mat["youngs_modulus"], mat["density"]
    lam = E * nu / ((1 + nu) * (1 - 2 * nu))
    mu = E / (2 * (1 + nu))
    c = np.sqrt(((lam + 2 * mu) if polarization == "P" else mu) / rho)
    R = 1e-3
    width = columns * np.sqrt(3) * R
    ramp = ramp_spacings * 2 * R / c
    drive = (1e-3, 0.0) if polarization == "P" else (0.0, 1e-3)
    fixed = "y" if polarization == "P" else "x"
    data = scenes.patch(link_law, nu, across=columns, rows=rows, strain=strain)
    data["boundary"] = [
        {"model": "velocity", "face": "left", "velocity": list(drive), "ramp_time": ramp},
        {"model": "fixed", "face": "bottom", "components": [fixed]},
        {"model": "fixed", "face": "top", "components": [fixed]},
    ]
    data["time"] = {"end": 0.8 * width / c + ramp}
    return data, c


def measure(link_law: str, nu: float, polarization: str, **kw) -> dict:
    """Measured and exact long-wave speed [m/s] for a formulation."""
    data, c_exact = strip_scene(link_law, nu, polarization, **kw)
    sim = scenes.make(data)
    a = sim.arrays
    x = a["X"][:, 0]
    cols = np.unique(np.round(x / x.min()).astype(int))
    width = x.max()
    stations = [np.flatnonzero(np.isclose(x, x[np.argmin(np.abs(x - s * width))]))
                for s in (0.25, 0.55)]
    comp = 0 if polarization == "P" else 1
    v0 = 1e-3
    dt = sim.dt
    sim.compute_forces()
    times, vel = [0.0], [[0.0, 0.0]]
    n_chunk = 2
    while sim.time < sim.scene.time.end:
        sim.advance(n_chunk, dt)
        times.append(sim.time)
        vel.append([float(a["v"][s, comp].mean()) for s in stations])
    times, vel = np.asarray(times), np.asarray(vel)
    arrivals = []
    for k in range(2):
        above = np.flatnonzero(vel[:, k] >= 0.5 * v0)
        i = above[0]
        t0, t1, v_a, v_b = times[i - 1], times[i], vel[i - 1, k], vel[i, k]
        arrivals.append(t0 + (0.5 * v0 - v_a) / (v_b - v_a) * (t1 - t0))
    dx = a["X"][stations[1][0], 0] - a["X"][stations[0][0], 0]
    c = dx / (arrivals[1] - arrivals[0])
    del cols
    return {"measured": float(c), "exact": float(c_exact), "error": float(c / c_exact - 1.0)}
