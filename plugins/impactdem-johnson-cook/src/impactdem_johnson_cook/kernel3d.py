"""The rate- and temperature-dependent J2 return map for a full 3D deformation gradient.

The same flow rule as :mod:`impactdem_johnson_cook.kernel` (its :func:`return_map`: bracketed
Newton on the plastic multiplier, rate dg/dt over the real step, rate factor 1 at dt = 0, the
staggered adiabatic temperature T_n+1 = T_n + beta dw_p / (rho c_p)) on the core's 3D Hencky
kinematics (:func:`impactdem.models.plasticity3d.hencky_trial3` /
:func:`~impactdem.models.plasticity3d.hencky_commit3`, docs/theory.md §11.5): trial
b_e = F C_p^-1 F^T, principal Hencky strains, radial return of the deviator, P = tau F^-T,
sigma = tau / J (xx, yy, zz, xy, yz, xz).

params: as the 2D kernel (K, mu, rho, c_p, beta, law, law constants).
state (n, 12): C_p^-1 (row-major 3 x 3), eps_p [1], T [K], plastic strain rate [1/s].
"""

from __future__ import annotations

import math

from numba import njit

from impactdem.models.plasticity3d import hencky_commit3, hencky_trial3, zero_stress3

from .kernel import return_map

N_STATE3 = 12
EPS3, TEMP3, RATE3 = 9, 10, 11


@njit
def viscoplastic_stress3(F, flag, P, sigma, state, volume, energy, params, dt):
    """3D stress update of every element with a strain fit (flag < 2; the others carry no
    stress and keep their state); returns the stored elastic energy [J] and adds the plastic
    work of this update to energy[4].

    Not ``cache=True``: it calls the Hencky helpers of impactdem.models.plasticity3d (the
    engine's step module, whose hash covers that file, is cached instead)."""
    K = params[0]
    mu = params[1]
    heat = params[4] / (params[2] * params[3])  # beta / (rho c_p) [K m^3/J]
    law = int(params[5])
    e_total = 0.0
    wp = 0.0
    for i in range(F.shape[0]):
        if flag[i] >= 2:
            zero_stress3(P, sigma, i)
            continue
        v, m, d0, d1, d2 = hencky_trial3(F, state, i)
        q = 2.0 * mu * math.sqrt(1.5 * (d0 * d0 + d1 * d1 + d2 * d2))
        eps_n = state[i, EPS3]
        dg, w, rate = return_map(law, params, q, mu, eps_n, state[i, TEMP3], dt,
                                 state[i, RATE3])
        plastic = dg > 0.0
        if plastic:
            s = 1.0 - 3.0 * mu * dg / q
            d0 *= s
            d1 *= s
            d2 *= s
            wp += volume[i] * w
            state[i, EPS3] = eps_n + dg
            state[i, TEMP3] += heat * w
        state[i, RATE3] = rate
        e_total += volume[i] * hencky_commit3(F, P, sigma, state, i, K, mu, v, m, d0, d1, d2,
                                              plastic)
    energy[4] += wp
    return e_total
