"""The lattice-compression measure of the adaptive time step for 3D lattices (issue 13).

:func:`impactdem.engine.timestep.compression_ratio` measures link stretch from the x, y
components and the 2x2 block of F, so in 3D it misses compression along z. This is the same
measure for positions (n, 3) and a full F (n, 3, 3): the smallest stretch |x_ij| / L0 over the
intact links and, with F, the smallest singular value of F over the elements with a strain fit
(sqrt of the smallest eigenvalue of F^T F). The engine calls it when the positions are 3D
(``Simulation._compression``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def compression_ratio3(x, links, intact, L0, F, has_F, free):
    """min over intact links of |x_ij| / L0 and, with F, over elements with a fit of the
    smallest singular value of F (3D)."""
    s = 1.0e300
    for l in range(links.shape[0]):
        if intact[l] == 0:
            continue
        i = links[l, 0]
        j = links[l, 1]
        d = math.sqrt((x[j, 0] - x[i, 0]) ** 2 + (x[j, 1] - x[i, 1]) ** 2
                      + (x[j, 2] - x[i, 2]) ** 2)
        s = min(s, d / L0[l])
    if has_F:
        C = np.empty((3, 3))
        for e in range(F.shape[0]):
            if free[e]:
                continue
            for a in range(3):
                for b in range(3):
                    c = 0.0
                    for k in range(3):
                        c += F[e, k, a] * F[e, k, b]
                    C[a, b] = c
            w = np.linalg.eigvalsh(C)
            s = min(s, math.sqrt(max(w[0], 0.0)))
    return s
