"""Rate- and temperature-dependent J2 return map on the core's finite-strain Hencky update.

Per element the trial elastic Hencky strain comes from ``impactdem.models.plasticity`` (the same
kinematics as the built-in ``j2-linear-hardening``: objective, exact exponential map). The
return map solves the consistency condition of the viscoplastic (overstress-free, "consistent")
formulation by a bracketed Newton iteration on the plastic multiplier dg >= 0:

    q_trial - 3 mu dg = sigma_y(eps_p,n + dg, dg / dt, T_n),

with the flow stress sigma_y of the chosen law (:func:`flow_stress`). The rate is the backward
difference dg/dt over the engine's real time step; at dt = 0 (the engine's time-step
calibration, whose state is discarded) the rate factor is 1: the rate-independent limit. The
temperature is staggered (the flow stress uses the temperature at the start of the step, the
usual explicit-code practice; the step is ~ns), then raised adiabatically:
T_n+1 = T_n + beta dw_p / (rho c_p), with dw_p = ½ (sigma_y(eps_p,n) + sigma_y(eps_p,n+1)) dg
the plastic work per reference volume (exact for linear hardening; the same number is booked in
energy bucket 4, so the heat is beta times the booked plastic work).

params: K, mu [Pa], rho [kg/m^3], c_p [J/kg/K], beta [1], law (0 Johnson-Cook, 1
Cowper-Symonds), then the law's constants (``PARAM_NAMES``).
state: C_p^-1 (00, 11, 01, 22), eps_p [1], T [K], plastic strain rate [1/s].
"""

from __future__ import annotations

import math

from numba import njit

from impactdem.models.plasticity import hencky_commit, hencky_trial

JOHNSON_COOK = 0
COWPER_SYMONDS = 1
N_STATE = 7
LAW_OFFSET = 6
PARAM_NAMES = {
    JOHNSON_COOK: ("A [Pa]", "B [Pa]", "n", "C", "eps0_dot [1/s]", "m", "T_room [K]",
                   "T_melt [K]"),
    COWPER_SYMONDS: ("sigma_0 [Pa]", "H [Pa]", "D [1/s]", "q"),
}
MAX_ITER = 80
REL_TOL = 1e-13


@njit(fastmath={"nsz", "arcp", "contract", "reassoc"})
def flow_stress(law, p, eps, rate, T):
    """(sigma_y [Pa], d sigma_y/d eps_p [Pa], d sigma_y/d rate [Pa s]) of the law at plastic
    strain ``eps``, plastic strain rate ``rate`` [1/s] and temperature ``T`` [K].

    Johnson-Cook: (A + B eps^n)(1 + C ln(rate/eps0)) (1 - T*^m), T* = (T - T_room)/(T_melt -
    T_room) clipped to [0, 1], rate factor 1 below eps0 (no softening at quasi-static rates).
    Cowper-Symonds: (sigma_0 + H eps)(1 + (rate/D)^(1/q)).
    """
    o = LAW_OFFSET
    if law == JOHNSON_COOK:
        A = p[o]
        B = p[o + 1]
        n = p[o + 2]
        C = p[o + 3]
        e0 = p[o + 4]
        m = p[o + 5]
        Tr = p[o + 6]
        Tm = p[o + 7]
        if eps > 0.0:
            static = A + B * eps ** n
            dstatic = B * n * eps ** (n - 1.0)
        else:
            static = A
            dstatic = B if n == 1.0 else math.inf
        if rate > e0 and C != 0.0:
            fr = 1.0 + C * math.log(rate / e0)
            dfr = C / rate
        else:
            fr = 1.0
            dfr = 0.0
        ts = (T - Tr) / (Tm - Tr)
        if ts <= 0.0:
            th = 1.0
        elif ts >= 1.0:
            th = 0.0
        else:
            th = 1.0 - ts ** m
        return static * fr * th, dstatic * fr * th, static * dfr * th
    s0 = p[o]
    H = p[o + 1]
    D = p[o + 2]
    q = p[o + 3]
    static = s0 + H * eps
    if rate > 0.0 and D < math.inf:
        g = (rate / D) ** (1.0 / q)
        fr = 1.0 + g
        dfr = g / (q * rate)
    else:
        fr = 1.0
        dfr = 0.0
    return static * fr, H * fr, static * dfr


@njit(fastmath={"nsz", "arcp", "contract", "reassoc"})
def return_map(law, p, q_trial, mu, eps_n, T, dt):
    """Plastic multiplier dg [1] with q_trial - 3 mu dg = sigma_y(eps_n + dg, dg/dt, T) (dt = 0:
    rate factor 1), bracketed in [0, q_trial/(3 mu)] and solved by Newton safeguarded by
    bisection to REL_TOL x q_trial. Returns 0 if the trial state is inside the static surface."""
    y0, _, _ = flow_stress(law, p, eps_n, 0.0, T)
    if q_trial <= y0:
        return 0.0
    lo = 0.0
    hi = q_trial / (3.0 * mu)
    inv_dt = 1.0 / dt if dt > 0.0 else 0.0
    # start from the linear-hardening estimate with the hardening slope at eps_n
    _, h0, _ = flow_stress(law, p, eps_n + 1e-12, 0.0, T)
    x = (q_trial - y0) / (3.0 * mu + min(h0, 1e3 * mu))
    for _ in range(MAX_ITER):
        if not (lo < x < hi):
            x = 0.5 * (lo + hi)
        s, ds_de, ds_dr = flow_stress(law, p, eps_n + x, x * inv_dt, T)
        f = q_trial - 3.0 * mu * x - s
        if abs(f) <= REL_TOL * q_trial:
            return x
        if f > 0.0:
            lo = x
        else:
            hi = x
        if hi - lo <= 1e-15 * hi:
            return x
        df = -3.0 * mu - ds_de - ds_dr * inv_dt
        x = x - f / df if df < 0.0 and math.isfinite(df) else 0.5 * (lo + hi)
    return x


@njit(fastmath={"nsz", "arcp", "contract", "reassoc"})
def viscoplastic_stress(F, P, sigma, state, volume, energy, params, dt):
    """Stress update of every element with the law in ``params`` (module docstring); returns
    the stored elastic energy [J] and adds the plastic work of this update to energy[4].

    Not ``cache=True``: it inlines the Hencky helpers of impactdem.models.plasticity (the
    engine's step module, whose hash covers that file, is cached instead)."""
    K = params[0]
    mu = params[1]
    heat = params[4] / (params[2] * params[3])  # beta / (rho c_p) [K m^3/J]
    law = int(params[5])
    e_total = 0.0
    wp = 0.0
    for i in range(F.shape[0]):
        cs, sn, mean, d1, d2, d3 = hencky_trial(F, state, i)
        q = 2.0 * mu * math.sqrt(1.5 * (d1 * d1 + d2 * d2 + d3 * d3))
        eps_n = state[i, 4]
        T = state[i, 5]
        dg = return_map(law, params, q, mu, eps_n, T, dt)
        plastic = dg > 0.0
        if plastic:
            rate = dg / dt if dt > 0.0 else 0.0
            s_old, _, _ = flow_stress(law, params, eps_n, rate, T)
            s_new, _, _ = flow_stress(law, params, eps_n + dg, rate, T)
            w = 0.5 * (s_old + s_new) * dg
            s = 1.0 - 3.0 * mu * dg / q
            d1 *= s
            d2 *= s
            d3 *= s
            wp += volume[i] * w
            state[i, 4] = eps_n + dg
            state[i, 5] = T + heat * w
            state[i, 6] = rate
        else:
            state[i, 6] = 0.0
        e_total += volume[i] * hencky_commit(F, P, sigma, state, i, K, mu, cs, sn, mean,
                                             d1, d2, d3, plastic)
    energy[4] += wp
    return e_total
