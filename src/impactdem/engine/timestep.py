"""Stable time step of the assembled model (docs/theory.md §5).

The largest eigenfrequency omega_max of M^-1 K is estimated by power iteration on the linearised
internal force (strain + internal phases, finite difference about the reference state), then
raised by the bounds that one-sided models (walls, contacts) declare. Central difference is stable
for dt < 2/omega_max. Power iteration approaches omega_max from below, so a 5 % margin is applied.
"""

from __future__ import annotations

import math

import numpy as np

MARGIN = 1.05


def omega_max(apply_k, mass: np.ndarray, n_iter: int = 80, seed: int = 1) -> float:
    """Largest sqrt(eigenvalue) of M^-1 K, where ``apply_k(u)`` returns K u (n, 2)."""
    rng = np.random.default_rng(seed)
    y = rng.standard_normal((mass.size, 2))
    lam = 0.0
    for _ in range(n_iter):
        y /= math.sqrt(float(np.sum(mass[:, None] * y * y)))
        ky = apply_k(y)
        lam = max(lam, float(np.sum(y * ky)))
        y = ky / mass[:, None]
        if not np.all(np.isfinite(y)):
            break
    return math.sqrt(max(lam, 0.0)) * MARGIN


def lattice_estimate(section_radius: float, p_wave_speed: float) -> float:
    """Pairwise-lattice estimate dt_crit = (sqrt(3)/2) d / c_p with d = 2R [s]."""
    return 0.5 * math.sqrt(3.0) * 2.0 * section_radius / p_wave_speed
