"""Strain measures from the deformation gradient F (n, 3, 3), in numba (physics.md §3.5).

F has the block form of the strain operator: an in-plane 2x2 block and the hoop / out-of-plane
stretch F_22 (F_02 = F_12 = F_20 = F_21 = 0). Measures:

- ``small``:          eps = sym(F) - I (not objective: a rigid rotation gives eps != 0);
- ``green-lagrange``: E = (F^T F - I) / 2;
- ``hencky``:         h = ln(b) / 2, b = F F^T (spatial logarithmic strain).

Green-Lagrange and Hencky are objective: a superposed rotation x -> Q x (F -> Q F) leaves E
unchanged and rotates h -> Q h Q^T; a rigid rotation of the reference state (F = Q) gives
E = 0 and h = 0.

The 2x2 logarithm is closed form: with mean m and half-spread s of the eigenvalues of b,
ln b = a I + beta (b - m I), a = ln(m^2 - s^2) / 2, beta = atanh(s/m)/s (-> 1/m as s -> 0), which
is accurate to rounding also for b = I + O(1e-16).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

MEASURES = {"small": 0, "green-lagrange": 1, "hencky": 2}


@njit(cache=True)
def strain_measure(F, code, out):
    """Write out (n, 4) = [e00, e11, e01, e22] of measure ``code`` (MEASURES) from F."""
    for i in range(F.shape[0]):
        f00 = F[i, 0, 0]
        f01 = F[i, 0, 1]
        f10 = F[i, 1, 0]
        f11 = F[i, 1, 1]
        f22 = F[i, 2, 2]
        if code == 0:
            out[i, 0] = f00 - 1.0
            out[i, 1] = f11 - 1.0
            out[i, 2] = 0.5 * (f01 + f10)
            out[i, 3] = f22 - 1.0
        elif code == 1:
            out[i, 0] = 0.5 * (f00 * f00 + f10 * f10 - 1.0)
            out[i, 1] = 0.5 * (f01 * f01 + f11 * f11 - 1.0)
            out[i, 2] = 0.5 * (f00 * f01 + f10 * f11)
            out[i, 3] = 0.5 * (f22 * f22 - 1.0)
        else:
            b00 = f00 * f00 + f01 * f01
            b11 = f10 * f10 + f11 * f11
            b01 = f00 * f10 + f01 * f11
            m = 0.5 * (b00 + b11)
            s = math.hypot(0.5 * (b00 - b11), b01)
            t = s / m
            a = math.log(m) + 0.5 * math.log1p(-t * t)
            beta = (1.0 + t * t / 3.0 + t ** 4 / 5.0) / m if t < 1e-3 else math.atanh(t) / s
            out[i, 0] = 0.5 * (a + beta * (b00 - m))
            out[i, 1] = 0.5 * (a + beta * (b11 - m))
            out[i, 2] = 0.5 * beta * b01
            out[i, 3] = math.log(abs(f22))
    return out


def strain_from_F(F: np.ndarray, measure: str) -> np.ndarray:
    """(n, 4) components [a0a0, a1a1, a0a1, out-of-plane] of the chosen strain measure.

    Same contract as ``impactdem.io.netcdf.strain_from_F`` (which handles a general 3x3 F).
    """
    F = np.ascontiguousarray(F, dtype=np.float64)
    return strain_measure(F, MEASURES[measure], np.empty((F.shape[0], 4)))
