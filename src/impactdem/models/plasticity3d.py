"""Finite-strain J2 plasticity for a full 3D deformation gradient (docs/theory.md §11.5).

The same law as :mod:`impactdem.models.plasticity` (Simo-type multiplicative plasticity on the
logarithmic elastic strain, exact exponential-map radial return for isotropic J2, linear
hardening), for F (3, 3) without the 2D block structure: trial b_e = F C_p^-1 F^T, its
eigen-decomposition b_e = sum_k lambda_k^2 v_k v_k^T, principal Hencky strains e_k = ln lambda_k,
Kirchhoff stress tau_k = K tr(e) + 2 mu dev(e)_k; on yield (sqrt(3/2)|dev tau| > sigma_y + H eps_p)
the deviator is scaled by 1 - 3 mu dgamma / q with dgamma = f / (3 mu + H); then
C_p^-1 = F^-1 b_e F^-T and P = tau F^-T. Stored energy W = mu |dev e|^2 + K/2 tr(e)^2; the
plastic work dgamma (sigma_y + H eps_p + H dgamma / 2) V0 (exact for linear hardening) goes to the
``plastic_work`` bucket.

State per element (10,): C_p^-1 (row-major 3 x 3, starting at I) and eps_p. The kinematics
are split into :func:`hencky_trial3` (trial principal Hencky strains) and :func:`hencky_commit3`
(stress, Cauchy stress, plastic update) so other 3D return maps (plugin materials, e.g.
Johnson-Cook) reuse them around their own flow rule; they read and write the first nine state
columns only.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange


def initial_state(n: int) -> np.ndarray:
    """(n, 10): C_p^-1 = I, eps_p = 0."""
    s = np.zeros((n, 10))
    s[:, 0] = s[:, 4] = s[:, 8] = 1.0
    return s


@njit(cache=True)
def hencky_trial3(F, state, i):
    """Trial elastic state of element i: (v (3, 3) eigenvectors of b_e = F C_p^-1 F^T,
    mean Hencky strain m = tr(e)/3, deviatoric principal strains d0, d1, d2 [1]).
    C_p^-1 is read from state[i, 0:9]."""
    f = F[i]
    be = np.empty((3, 3))
    for a in range(3):
        for b in range(3):
            s = 0.0
            for c in range(3):
                for d in range(3):
                    s += f[a, c] * state[i, 3 * c + d] * f[b, d]
            be[a, b] = s
    w, v = np.linalg.eigh(be)
    e0 = 0.5 * math.log(w[0])
    e1 = 0.5 * math.log(w[1])
    e2 = 0.5 * math.log(w[2])
    m = (e0 + e1 + e2) / 3.0
    return v, m, e0 - m, e1 - m, e2 - m


@njit(cache=True)
def hencky_commit3(F, P, sigma, state, i, K, mu, v, m, d0, d1, d2, plastic):
    """Kirchhoff stress tau = sum_k (3 K m + 2 mu d_k) v_k v_k^T of the (returned) elastic
    strains, P_i = tau F^-T, sigma_i = tau / J (xx, yy, zz, xy, yz, xz) and, if ``plastic``,
    C_p^-1 = F^-1 b_e F^-T into state[i, 0:9]. Returns the stored energy density
    W = mu |dev e|^2 + K/2 tr(e)^2 [J/m^3]."""
    f = F[i]
    tr = 3.0 * m
    t0 = K * tr + 2.0 * mu * d0
    t1 = K * tr + 2.0 * mu * d1
    t2 = K * tr + 2.0 * mu * d2
    a00, a01, a02 = f[0, 0], f[0, 1], f[0, 2]
    a10, a11, a12 = f[1, 0], f[1, 1], f[1, 2]
    a20, a21, a22 = f[2, 0], f[2, 1], f[2, 2]
    c00 = a11 * a22 - a12 * a21
    c01 = a12 * a20 - a10 * a22
    c02 = a10 * a21 - a11 * a20
    J = a00 * c00 + a01 * c01 + a02 * c02
    inv = np.empty((3, 3))  # F^-1 = cof(F)^T / J
    inv[0, 0] = c00 / J
    inv[1, 0] = c01 / J
    inv[2, 0] = c02 / J
    inv[0, 1] = (a02 * a21 - a01 * a22) / J
    inv[1, 1] = (a00 * a22 - a02 * a20) / J
    inv[2, 1] = (a01 * a20 - a00 * a21) / J
    inv[0, 2] = (a01 * a12 - a02 * a11) / J
    inv[1, 2] = (a02 * a10 - a00 * a12) / J
    inv[2, 2] = (a00 * a11 - a01 * a10) / J
    tau = np.empty((3, 3))
    for a in range(3):
        for b in range(3):
            tau[a, b] = v[a, 0] * t0 * v[b, 0] + v[a, 1] * t1 * v[b, 1] + v[a, 2] * t2 * v[b, 2]
    if plastic:  # C_p^-1 = F^-1 b_e F^-T with b_e = sum_k exp(2 e_k) v_k v_k^T
        x0 = math.exp(2.0 * (d0 + m))
        x1 = math.exp(2.0 * (d1 + m))
        x2 = math.exp(2.0 * (d2 + m))
        bnew = np.empty((3, 3))
        for a in range(3):
            for b in range(3):
                bnew[a, b] = v[a, 0] * x0 * v[b, 0] + v[a, 1] * x1 * v[b, 1] \
                    + v[a, 2] * x2 * v[b, 2]
        for a in range(3):
            for b in range(3):
                s = 0.0
                for c in range(3):
                    for d in range(3):
                        s += inv[a, c] * bnew[c, d] * inv[b, d]
                state[i, 3 * a + b] = s
    for a in range(3):
        for b in range(3):
            p = 0.0
            for c in range(3):
                p += tau[a, c] * inv[b, c]
            P[i, a, b] = p
    sigma[i, 0] = tau[0, 0] / J
    sigma[i, 1] = tau[1, 1] / J
    sigma[i, 2] = tau[2, 2] / J
    sigma[i, 3] = tau[0, 1] / J
    sigma[i, 4] = tau[1, 2] / J
    sigma[i, 5] = tau[0, 2] / J
    return mu * (d0 * d0 + d1 * d1 + d2 * d2) + 0.5 * K * tr * tr


@njit(cache=True)
def zero_stress3(P, sigma, i):
    """An element without a strain fit carries no stress."""
    for a in range(3):
        for b in range(3):
            P[i, a, b] = 0.0
    for a in range(6):
        sigma[i, a] = 0.0


@njit(cache=True)
def j2_hencky_stress3(F, volume, flag, P, sigma, state, energy, params):
    """P (n, 3, 3) and Cauchy sigma (n, 6: xx, yy, zz, xy, yz, xz) from F and the plastic state
    (committed); returns the stored energy sum V0 W [J]. params: K, mu [Pa], sigma_y0 [Pa],
    H [Pa]. Elements without a strain fit (flag >= 2) carry no stress."""
    e_tot = 0.0
    for i in range(F.shape[0]):
        e, w = _j2_element3(i, F, volume, flag, P, sigma, state, params)
        energy[4] += w
        e_tot += e
    return e_tot


# Not cached on its own: compiled into the parallel step module (engine/codegen.py).
@njit(parallel=True)
def j2_hencky_stress3_parallel(F, volume, flag, P, sigma, state, energy, params):
    """:func:`j2_hencky_stress3` on the threads: P, sigma and state do not depend on the
    thread count; the energies are summed per thread (equal to the serial sums to round-off)."""
    e_tot = 0.0
    wp = 0.0
    for i in prange(F.shape[0]):
        e, w = _j2_element3(i, F, volume, flag, P, sigma, state, params)
        wp += w
        e_tot += e
    energy[4] += wp
    return e_tot


@njit(inline="always")
def _j2_element3(i, F, volume, flag, P, sigma, state, params):
    """Element i: (stored energy V0 W [J], plastic work of the step [J])."""
    if flag[i] >= 2:
        zero_stress3(P, sigma, i)
        return 0.0, 0.0
    K = params[0]
    mu = params[1]
    H = params[3]
    v, m, d0, d1, d2 = hencky_trial3(F, state, i)
    q = math.sqrt(1.5) * 2.0 * mu * math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    ep = state[i, 9]
    sy = params[2] + H * ep
    plastic = q > sy
    w = 0.0
    if plastic:
        dg = (q - sy) / (3.0 * mu + H)
        fac = 1.0 - 3.0 * mu * dg / q
        d0 *= fac
        d1 *= fac
        d2 *= fac
        state[i, 9] = ep + dg
        w = volume[i] * dg * (sy + 0.5 * H * dg)
    return volume[i] * hencky_commit3(F, P, sigma, state, i, K, mu, v, m, d0, d1, d2,
                                      plastic), w
