"""Stability of a formulation: eigenvalues of the assembled stiffness of a free patch and a
dynamic run with random initial velocities (docs/validation.md, "Stability suite")."""

from __future__ import annotations

import numpy as np


def assembled_stiffness(sim, h: float | None = None) -> np.ndarray:
    """K (2n x 2n) by central differences of the internal force about the reference state.

    The kernels are linear in u near the reference up to O(u^2), so the central difference is
    exact to O(h^2); h = 1e-7 R.
    """
    a = sim.arrays
    n = a["x"].shape[0]
    h = h or 1e-7 * sim.lattice.section_radius
    saved = {k: v.copy() for k, v in a.items()}
    K = np.empty((2 * n, 2 * n))
    for dof in range(2 * n):
        cols = []
        for s in (1.0, -1.0):
            a["x"][:] = a["X"]
            a["x"][dof // 2, dof % 2] += s * h
            sim.module.internal_forces(0.0, 0.0, *sim.args())
            cols.append(a["f"].reshape(-1).copy())
            for k, v in saved.items():
                a[k][...] = v
        K[:, dof] = -(cols[0] - cols[1]) / (2 * h)
    return K


def eigen_census(K: np.ndarray, rel_tol: float = 1e-8) -> dict:
    """Counts of negative and zero eigenvalues (relative to the largest), and symmetry error."""
    sym = np.abs(K - K.T).max() / np.abs(K).max()
    w = np.linalg.eigvalsh(0.5 * (K + K.T))
    scale = np.abs(w).max()
    return {"negative": int(np.sum(w < -rel_tol * scale)),
            "zero": int(np.sum(np.abs(w) <= rel_tol * scale)),
            "min_over_max": float(w.min() / scale), "asymmetry": float(sym)}


def shadow_energy(sim) -> float:
    """Energy that central difference conserves exactly for a linear system [J]:
    ½ v_{n-1/2} M v_{n+1/2} + U(x_n) = E_total - (dt^2/8) sum |f|^2 / m."""
    a = sim.arrays
    kick = float(np.sum(a["f"] ** 2 / a["mass"][:, None]))
    return sim.energies()["total"] - sim.dt ** 2 / 8.0 * kick


def random_velocity_run(sim, steps: int = 10_000, dt_factor: float = 0.9, seed: int = 0,
                        speed: float = 1e-3, sample: int = 50) -> float:
    """Largest relative change of the shadow energy of a free body with random velocities run at
    ``dt_factor`` x dt_crit for ``steps`` steps (small amplitude: the linear regime, where the
    shadow energy is conserved to round-off by a stable scheme and grows if a mode is unstable).
    """
    rng = np.random.default_rng(seed)
    a = sim.arrays
    a["v"][:] = rng.standard_normal(a["v"].shape) * speed
    a["v"] -= (a["mass"][:, None] * a["v"]).sum(0) / a["mass"].sum()
    sim.dt = dt_factor * sim.dt_crit
    sim.compute_forces()
    e0 = shadow_energy(sim)
    worst = 0.0
    for _ in range(steps // sample):
        sim.advance(sample, sim.dt)
        e = shadow_energy(sim)
        if not np.isfinite(e):
            return float("inf")
        worst = max(worst, (e - e0) / e0)
        if worst > 1e6:
            return float("inf")
    return worst
