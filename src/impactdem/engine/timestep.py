"""Stable time step of the assembled model (docs/theory.md §5).

The largest eigenfrequency omega_max of M^-1 K is estimated by power iteration on the linearised
internal force (strain + internal phases, finite difference about the reference state), then
raised by the bounds that one-sided models (walls, contacts) declare. Central difference is stable
for dt < 2/omega_max. Power iteration approaches omega_max from below, so a 5 % margin is applied.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

MARGIN = 1.05


def omega_max(apply_k, mass: np.ndarray, n_iter: int = 80, seed: int = 1,
              start: np.ndarray | None = None) -> tuple[float, np.ndarray]:
    """Largest sqrt(eigenvalue) of M^-1 K (with the margin) and the last iterate, where
    ``apply_k(u)`` returns K u (n, 2); ``start`` warm-starts the iteration."""
    rng = np.random.default_rng(seed)
    y = rng.standard_normal((mass.size, 2)) if start is None else start.copy()
    lam = 0.0
    for _ in range(n_iter):
        norm = math.sqrt(float(np.sum(mass[:, None] * y * y)))
        if not norm > 0.0:  # no internal stiffness at all (free particles)
            break
        y /= norm
        ky = apply_k(y)
        lam = max(lam, float(np.sum(y * ky)))
        y = ky / mass[:, None]
        if not np.all(np.isfinite(y)):
            break
    return math.sqrt(max(lam, 0.0)) * MARGIN, y


def lattice_estimate(section_radius: float, p_wave_speed: float) -> float:
    """Pairwise-lattice estimate dt_crit = (sqrt(3)/2) d / c_p with d = 2R [s]."""
    return 0.5 * math.sqrt(3.0) * 2.0 * section_radius / p_wave_speed


@njit(cache=True)
def compression_ratio(x, links, intact, L0, F, has_F, free):
    """min over intact links of |x_ij|/L0 and, with F, over elements with a strain fit of the
    smallest in-plane singular value of F: how much finer the lattice has become since the
    reference state. The stable step scales with it (the stiffness of a link, or of nodal
    integration, grows as 1/s^2). Broken links and free elements carry no stiffness."""
    s = 1.0e300
    for l in range(links.shape[0]):
        if intact[l] == 0:
            continue
        i = links[l, 0]
        j = links[l, 1]
        d = math.sqrt((x[j, 0] - x[i, 0]) ** 2 + (x[j, 1] - x[i, 1]) ** 2)
        s = min(s, d / L0[l])
    if has_F:
        for i in range(F.shape[0]):
            if free[i]:
                continue
            a = F[i, 0, 0]
            b = F[i, 0, 1]
            c = F[i, 1, 0]
            d = F[i, 1, 1]
            q = 0.5 * (a * a + b * b + c * c + d * d)
            det = abs(a * d - b * c)
            smin = math.sqrt(max(q - math.sqrt(max(q * q - det * det, 0.0)), 0.0))
            s = min(s, smin)
    return s
