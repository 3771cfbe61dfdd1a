"""Finite-strain J2 plasticity on the logarithmic elastic strain (docs/theory.md §6).

Hyperelastic-based multiplicative plasticity (Simo 1992 type): the trial elastic left Cauchy-Green
tensor b_e = F C_p^-1 F^T, Hencky strain e = ½ ln b_e, Kirchhoff stress tau = K tr(e) I + 2 mu
dev(e),
radial return of dev(tau) on the von Mises surface sqrt(3/2)|dev tau| = sigma_y + H eps_p in the
principal frame (exact exponential-map return for isotropic J2), then C_p^-1 = F^-1 b_e F^-T.
Chosen over a hypoelastic Jaumann rate because it is objective by construction, has no rate
integration error at the 4-5 plastic strain of a Taylor impact face, and gives a stored energy
W = mu |dev e|^2 + K/2 tr(e)^2 for the energy balance.

Per element: F (3,3) with the hoop/out-of-plane stretch in [2,2]; P first Piola-Kirchhoff (same
layout); sigma (4,) Cauchy (a0a0, a1a1, a0a1, out-of-plane); state (5,) = C_p^-1 (00, 11, 01, 22),
eps_p.

The kinematics are two jitted helpers shared by every isotropic J2 law (:func:`hencky_trial`,
:func:`hencky_commit`); a law only supplies the scalar return map (how far to scale the trial
deviator). Rate- and temperature-dependent laws (plugins such as ``impactdem-johnson-cook``) call
the same helpers, so they inherit objectivity and the exact exponential-map update.
"""

from __future__ import annotations

import math

from numba import njit

INF_YIELD = 1e300
"""Yield stress the legacy ``yield_parameters()`` reports for a material that never yields."""

_FM = {"nsz", "arcp", "contract", "reassoc"}


@njit(cache=True, fastmath=_FM, inline="always")
def hencky_trial(F, state, i):
    """Trial elastic Hencky strain of element ``i`` in the principal frame of the in-plane part.

    Returns (c2, s2, mean, d1, d2, d3): cos and sin of *twice* the principal angle (the frame
    enters :func:`hencky_commit` only through cos^2, sin^2 and cos sin, so no atan2/cos/sin is
    evaluated: 67 -> 50 ns per element, benchmarks/bench_step_cost.py --kernels), tr(e)/3 and the
    deviatoric principal logarithmic strains (in-plane 1, 2 and out-of-plane 3) [1]. Callers
    pass (c2, s2) on to :func:`hencky_commit` unchanged.
    """
    f00 = F[i, 0, 0]
    f01 = F[i, 0, 1]
    f10 = F[i, 1, 0]
    f11 = F[i, 1, 1]
    ftt = F[i, 2, 2]
    c00 = state[i, 0]
    c11 = state[i, 1]
    c01 = state[i, 2]
    ctt = state[i, 3]
    # trial b_e = F Cp^-1 F^T (in-plane) and hoop component
    a00 = f00 * c00 + f01 * c01
    a01 = f00 * c01 + f01 * c11
    a10 = f10 * c00 + f11 * c01
    a11 = f10 * c01 + f11 * c11
    b00 = a00 * f00 + a01 * f01
    b11 = a10 * f10 + a11 * f11
    b01 = a00 * f10 + a01 * f11
    btt = ftt * ftt * ctt
    # principal frame of the in-plane part
    m = 0.5 * (b00 + b11)
    h = 0.5 * (b00 - b11)
    d = math.sqrt(h * h + b01 * b01)
    if d > 0.0:  # cos 2 theta, sin 2 theta of the principal frame
        c2 = h / d
        s2 = b01 / d
    else:  # isotropic in-plane b_e: any frame (atan2(0, 0) = 0 before)
        c2 = 1.0
        s2 = 0.0
    e1 = 0.5 * math.log(m + d)
    e2 = 0.5 * math.log(m - d)
    e3 = 0.5 * math.log(btt)
    mean = (e1 + e2 + e3) / 3.0
    return c2, s2, mean, e1 - mean, e2 - mean, e3 - mean


@njit(cache=True, fastmath=_FM, inline="always")
def hencky_commit(F, P, sigma, state, i, K, mu, c2, s2, mean, d1, d2, d3, plastic):
    """Write P and sigma of element ``i`` from the (returned) elastic strain; if ``plastic``,
    also the new C_p^-1 = F^-1 b_e F^-T into state[i, :4]. (c2, s2): the principal frame as
    :func:`hencky_trial` returns it. Returns the stored energy density
    mu |dev e|^2 + K/2 tr(e)^2 [J/m^3]."""
    f00 = F[i, 0, 0]
    f01 = F[i, 0, 1]
    f10 = F[i, 1, 0]
    f11 = F[i, 1, 1]
    ftt = F[i, 2, 2]
    det = f00 * f11 - f01 * f10
    idet = 1.0 / det
    iftt = 1.0 / ftt
    cc = 0.5 * (1.0 + c2)  # cos^2 theta
    ss = 0.5 * (1.0 - c2)  # sin^2 theta
    cs = 0.5 * s2  # cos theta sin theta
    if plastic:
        l1 = math.exp(2.0 * (mean + d1))
        l2 = math.exp(2.0 * (mean + d2))
        n00 = l1 * cc + l2 * ss
        n11 = l1 * ss + l2 * cc
        n01 = (l1 - l2) * cs
        i00 = f11 * idet
        i01 = -f01 * idet
        i10 = -f10 * idet
        i11 = f00 * idet
        g00 = i00 * n00 + i01 * n01
        g01 = i00 * n01 + i01 * n11
        g10 = i10 * n00 + i11 * n01
        g11 = i10 * n01 + i11 * n11
        state[i, 0] = g00 * i00 + g01 * i01
        state[i, 1] = g10 * i10 + g11 * i11
        state[i, 2] = g00 * i10 + g01 * i11
        state[i, 3] = math.exp(2.0 * (mean + d3)) * (iftt * iftt)
    tr = 3.0 * mean
    p = K * tr
    t1 = p + 2.0 * mu * d1
    t2 = p + 2.0 * mu * d2
    t3 = p + 2.0 * mu * d3
    t00 = t1 * cc + t2 * ss
    t11 = t1 * ss + t2 * cc
    t01 = (t1 - t2) * cs
    # P = tau F^-T
    P[i, 0, 0] = (t00 * f11 - t01 * f01) * idet
    P[i, 0, 1] = (-t00 * f10 + t01 * f00) * idet
    P[i, 1, 0] = (t01 * f11 - t11 * f01) * idet
    P[i, 1, 1] = (-t01 * f10 + t11 * f00) * idet
    P[i, 2, 2] = t3 * iftt
    iJ = idet * iftt  # 1 / J
    sigma[i, 0] = t00 * iJ
    sigma[i, 1] = t11 * iJ
    sigma[i, 2] = t01 * iJ
    sigma[i, 3] = t3 * iJ
    return mu * (d1 * d1 + d2 * d2 + d3 * d3) + 0.5 * K * tr * tr


# fastmath without nnan/ninf: NaN and Inf still reach the health check (7 % faster, measured)
def j2_hencky_stress_scalar(F, P, sigma, state, volume, energy, params):
    """Stress update of every element, one element at a time with libm's log/exp (the update
    before the vectorised :func:`j2_hencky_stress`; its reference in the tests and benchmarks).
    Returns the stored elastic energy [J]; adds the plastic work [J] to energy[4].

    params: bulk modulus K, shear modulus mu, yield stress, plastic modulus H [Pa].
    """
    K = params[0]
    mu = params[1]
    y0 = params[2]
    H = params[3]
    e_total = 0.0
    wp = 0.0
    for i in range(F.shape[0]):
        e, w = _scalar_element(F, P, sigma, state, volume, i, K, mu, y0, H)
        e_total += e
        wp += w
    energy[4] += wp
    return e_total


@njit(cache=True, fastmath=_FM, inline="always")
def _scalar_element(F, P, sigma, state, volume, i, K, mu, y0, H):
    """One element's update (libm log/exp); returns (stored energy, plastic work) [J]."""
    c2, s2, mean, d1, d2, d3 = hencky_trial(F, state, i)
    q = 2.0 * mu * math.sqrt(1.5 * (d1 * d1 + d2 * d2 + d3 * d3))
    eps_p = state[i, 4]
    yld = y0 + H * eps_p
    plastic = q > yld
    wp = 0.0
    if plastic:
        dg = (q - yld) / (3.0 * mu + H)
        s = 1.0 - 3.0 * mu * dg / q
        d1 *= s
        d2 *= s
        d3 *= s
        wp = volume[i] * dg * (yld + 0.5 * H * dg)
        state[i, 4] = eps_p + dg
    e = volume[i] * hencky_commit(F, P, sigma, state, i, K, mu, c2, s2, mean,
                                  d1, d2, d3, plastic)
    return e, wp


j2_hencky_stress_scalar = njit(cache=True, fastmath=_FM)(j2_hencky_stress_scalar)
