"""The built-in materials' 3D stress updates (``Material.stress_setup_3d``, docs/theory.md §11.5).

For a full 3 x 3 deformation gradient (the 3D strain recovery ``least-squares-3d``):

- a material that never yields (``elastic``): the compressible neo-Hookean energy
  W(F) = mu/2 (tr F^T F - 3) - mu ln J + lambda/2 (ln J)^2, P = mu (F - F^-T) + lambda ln J F^-T,
  sigma = P F^T / J = (mu (b - I) + lambda ln J I) / J; its linearisation at F = I is isotropic
  linear elasticity with (lambda, mu), it is objective and resists inversion (W -> inf as J -> 0);
- a linear-hardening J2 material (``j2-linear-hardening``): the Hencky J2 update of
  :mod:`impactdem.models.plasticity3d`.

Both go through the same contract as a plugin material (contracts/material.py): a ``stress``
kernel reading ``F`` and ``strain.flag`` and writing the shared ``P`` (n, 3, 3) and ``sigma``
(n, 6: xx, yy, zz, xy, yz, xz); the link law ``mls-stress-3d`` runs it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..interfaces import Kernel, Setup, SetupContext
from .plasticity import INF_YIELD
from .plasticity3d import initial_state, j2_hencky_stress3


@njit(cache=True)
def neo_hookean_stress(F, volume, flag, P, sigma, params):
    """P_i = mu (F - F^-T) + lambda ln J F^-T and the Cauchy stress sigma_i = P_i F_i^T / J_i
    (n, 6: xx, yy, zz, xy, yz, xz) for every element with a strain fit (flag < 2; others
    P = sigma = 0); returns the stored energy sum V0_i W(F_i) [J]. params: lambda, mu [Pa]."""
    lam = params[0]
    mu = params[1]
    e = 0.0
    for i in range(F.shape[0]):
        if flag[i] >= 2:
            for a in range(3):
                for b in range(3):
                    P[i, a, b] = 0.0
            for a in range(6):
                sigma[i, a] = 0.0
            continue
        a00, a01, a02 = F[i, 0, 0], F[i, 0, 1], F[i, 0, 2]
        a10, a11, a12 = F[i, 1, 0], F[i, 1, 1], F[i, 1, 2]
        a20, a21, a22 = F[i, 2, 0], F[i, 2, 1], F[i, 2, 2]
        c00 = a11 * a22 - a12 * a21
        c01 = a12 * a20 - a10 * a22
        c02 = a10 * a21 - a11 * a20
        c10 = a02 * a21 - a01 * a22
        c11 = a00 * a22 - a02 * a20
        c12 = a01 * a20 - a00 * a21
        c20 = a01 * a12 - a02 * a11
        c21 = a02 * a10 - a00 * a12
        c22 = a00 * a11 - a01 * a10
        J = a00 * c00 + a01 * c01 + a02 * c02
        if J <= 0.0:
            J = 1e-300  # inverted: the energy is infinite; the health check stops the run
        lnJ = math.log(J)
        s = (lam * lnJ - mu) / J  # (lambda ln J - mu) F^-T, F^-T = cofactor / J
        P[i, 0, 0] = mu * a00 + s * c00
        P[i, 0, 1] = mu * a01 + s * c01
        P[i, 0, 2] = mu * a02 + s * c02
        P[i, 1, 0] = mu * a10 + s * c10
        P[i, 1, 1] = mu * a11 + s * c11
        P[i, 1, 2] = mu * a12 + s * c12
        P[i, 2, 0] = mu * a20 + s * c20
        P[i, 2, 1] = mu * a21 + s * c21
        P[i, 2, 2] = mu * a22 + s * c22
        # sigma = P F^T / J = (mu (b - I) + lambda ln J I) / J, b = F F^T (cof F^T = J I)
        inv_j = 1.0 / J
        d = lam * lnJ - mu
        sigma[i, 0] = (mu * (a00 * a00 + a01 * a01 + a02 * a02) + d) * inv_j
        sigma[i, 1] = (mu * (a10 * a10 + a11 * a11 + a12 * a12) + d) * inv_j
        sigma[i, 2] = (mu * (a20 * a20 + a21 * a21 + a22 * a22) + d) * inv_j
        sigma[i, 3] = mu * (a00 * a10 + a01 * a11 + a02 * a12) * inv_j
        sigma[i, 4] = mu * (a10 * a20 + a11 * a21 + a12 * a22) * inv_j
        sigma[i, 5] = mu * (a00 * a20 + a01 * a21 + a02 * a22) * inv_j
        i1 = (a00 * a00 + a01 * a01 + a02 * a02 + a10 * a10 + a11 * a11 + a12 * a12
              + a20 * a20 + a21 * a21 + a22 * a22)
        e += volume[i] * (0.5 * mu * (i1 - 3.0) - mu * lnJ + 0.5 * lam * lnJ * lnJ)
    return e


def shared_stress_arrays(n: int) -> dict[str, np.ndarray]:
    """The arrays every 3D stress update writes: P (n, 3, 3) [Pa] and sigma (n, 6) [Pa]."""
    return {"P": np.zeros((n, 3, 3)), "sigma": np.zeros((n, 6))}


def builtin_stress_setup_3d(material, ctx: SetupContext) -> Setup:
    """The 3D stress update of a built-in material (module docstring): neo-Hookean when it
    never yields, Hencky J2 with linear hardening otherwise."""
    n = ctx.lattice.n_elements
    mu, lam = material.shear_modulus, material.lame_lambda
    y0, H = material.yield_parameters()
    shared = shared_stress_arrays(n)
    if y0 >= INF_YIELD:
        kernel = Kernel("stress", neo_hookean_stress,
                        ("F", "volume", "strain.flag", "P", "sigma", "self.params"))
        return Setup(arrays={"params": np.array([lam, mu])}, kernels=[kernel], shared=shared,
                     state=(), outputs={})
    kernel = Kernel("stress", j2_hencky_stress3,
                    ("F", "volume", "strain.flag", "P", "sigma", "self.state", "energy",
                     "self.params"))
    return Setup(arrays={"params": np.array([lam + 2.0 * mu / 3.0, mu, y0, H]),
                         "state": initial_state(n)},
                 kernels=[kernel], shared=shared, state=("state",),
                 derived={"yield stress / plastic modulus H [Pa]": (y0, H)},
                 outputs={"plastic_strain": ("self.state", 9, "1", "equivalent plastic strain")})
