"""Rate- and temperature-dependent J2 return map on the core's finite-strain Hencky update.

Per element the trial elastic Hencky strain comes from ``impactdem.models.plasticity`` (the same
kinematics as the built-in ``j2-linear-hardening``: objective, exact exponential map). The
return map solves the consistency condition of the viscoplastic (overstress-free, "consistent")
formulation by a bracketed Newton iteration on the plastic multiplier dg >= 0:

    q_trial - 3 mu dg = sigma_y(eps_p,n + dg, dg / dt, T_n),

with the flow stress sigma_y of the chosen law (:func:`flow_stress`). The rate is the backward
difference dg/dt over the engine's real time step; at dt = 0 (the engine's time-step
calibration, whose state is discarded) the rate factor is 1: the rate-independent limit.
Newton runs in ln(dg) on the rate-dependent branch, where the flow stress grows like ln(dg) or
a power of dg (4-7 iterations instead of 15 for the small increments of steady flow). The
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
REL_TOL = 1e-11


_FM = {"nsz", "arcp", "contract", "reassoc"}


@njit(fastmath=_FM)
def hardening(law, p, eps):
    """Quasi-static hardening and its slope: (h [Pa], dh/d eps [Pa]). Johnson-Cook A + B eps^n
    (slope infinite at eps = 0 for n < 1), Cowper-Symonds sigma_0 + H eps."""
    o = LAW_OFFSET
    if law == JOHNSON_COOK:
        if eps > 0.0:
            b = p[o + 1] * eps ** p[o + 2]
            return p[o] + b, p[o + 2] * b / eps
        return p[o], p[o + 1] if p[o + 2] == 1.0 else math.inf
    return p[o] + p[o + 1] * eps, p[o + 1]


@njit(fastmath=_FM)
def rate_factor(law, p, rate):
    """Strain-rate factor and its slope: (g [1], dg/d rate [s]) at plastic rate ``rate`` [1/s].
    Johnson-Cook 1 + C ln(rate/eps0_dot) above eps0_dot, else 1; Cowper-Symonds
    1 + (rate/D)^(1/q)."""
    o = LAW_OFFSET
    if law == JOHNSON_COOK:
        C = p[o + 3]
        e0 = p[o + 4]
        if rate > e0 and C != 0.0:
            return 1.0 + C * math.log(rate / e0), C / rate
        return 1.0, 0.0
    D = p[o + 2]
    if rate > 0.0 and D < math.inf:
        g = (rate / D) ** (1.0 / p[o + 3])
        return 1.0 + g, g / (p[o + 3] * rate)
    return 1.0, 0.0


@njit(fastmath=_FM)
def thermal_factor(law, p, T):
    """Johnson-Cook thermal softening 1 - T*^m, T* = (T - T_room)/(T_melt - T_room) clipped to
    [0, 1]; Cowper-Symonds: 1 (no softening)."""
    o = LAW_OFFSET
    if law != JOHNSON_COOK:
        return 1.0
    ts = (T - p[o + 6]) / (p[o + 7] - p[o + 6])
    if ts <= 0.0:
        return 1.0
    if ts >= 1.0:
        return 0.0
    return 1.0 - ts ** p[o + 5]


@njit(fastmath=_FM)
def flow_stress(law, p, eps, rate, T):
    """(sigma_y [Pa], d sigma_y/d eps_p [Pa], d sigma_y/d rate [Pa s]) of the law at plastic
    strain ``eps``, plastic strain rate ``rate`` [1/s] and temperature ``T`` [K]: the product
    hardening x rate factor x thermal factor.

    Johnson-Cook: (A + B eps^n)(1 + C ln(rate/eps0)) (1 - T*^m), T* = (T - T_room)/(T_melt -
    T_room) clipped to [0, 1], rate factor 1 below eps0 (no softening at quasi-static rates).
    Cowper-Symonds: (sigma_0 + H eps)(1 + (rate/D)^(1/q)).
    """
    h, dh = hardening(law, p, eps)
    g, dg = rate_factor(law, p, rate)
    th = thermal_factor(law, p, T)
    return h * g * th, dh * g * th, h * dg * th


@njit(fastmath=_FM)
def rate_threshold(law, p):
    """Plastic strain rate [1/s] below which the rate factor is 1 (Johnson-Cook: eps0_dot;
    Cowper-Symonds: 0, its factor is smooth above 0)."""
    if law == JOHNSON_COOK:
        return p[LAW_OFFSET + 4]
    return 0.0


@njit(fastmath=_FM)
def return_map(law, p, q_trial, mu, eps_n, T, dt, rate_guess):
    """(dg [1], plastic work density [J/m^3], plastic rate [1/s]) of one update.

    dg solves q_trial - 3 mu dg = sigma_y(eps_n + dg, dg/dt, T) (dt = 0: rate factor 1),
    bracketed in [0, q_trial/(3 mu)] and solved by Newton safeguarded by bisection to REL_TOL x
    q_trial (1e-11, far below the kit's 1e-8); 0 if the trial state is inside the static
    surface. The work is ½ (sigma_y(eps_n) +
    sigma_y(eps_n + dg)) dg, both at the final rate and the start temperature."""
    th = thermal_factor(law, p, T)
    h0, _ = hardening(law, p, eps_n)
    y0 = h0 * th
    if q_trial <= y0:
        return 0.0, 0.0, 0.0
    lo = 0.0
    hi = q_trial / (3.0 * mu)
    inv_dt = 1.0 / dt if dt > 0.0 else 0.0
    xk = rate_threshold(law, p) * dt
    if dt > 0.0 and xk < rate_guess * dt < hi:
        # steady flow: start from the previous rate, on the rate-dependent branch
        x = rate_guess * dt
        log_newton = True
    else:
        # the linear-hardening estimate with the secant hardening slope over the perfectly
        # plastic increment (finite also where dh/d eps is infinite, eps_p = 0, n < 1)
        x = hi * (1.0 - y0 / q_trial)
        h1, _ = hardening(law, p, eps_n + x)
        x = (q_trial - y0) / (3.0 * mu + (h1 - h0) * th / x)
        log_newton = False
        if dt > 0.0:
            # the rate factor has a kink where the rate crosses its threshold (eps0_dot for
            # Johnson-Cook): split the bracket there so Newton works on one smooth branch;
            # above it the flow stress grows like C ln(dg) (or dg^(1/q)): Newton in ln(dg)
            log_newton = xk == 0.0
            if lo < xk < hi:
                hk, _ = hardening(law, p, eps_n + xk)
                gk, _ = rate_factor(law, p, xk * inv_dt)
                if q_trial - 3.0 * mu * xk - hk * gk * th > 0.0:
                    lo = xk
                    x = max(x, xk)
                    log_newton = True
                else:
                    hi = xk
    done = False
    h = h0
    g = 1.0
    for _ in range(MAX_ITER):
        if not (lo < x < hi):
            x = 0.5 * (lo + hi)
        h, dh = hardening(law, p, eps_n + x)
        g, dg = rate_factor(law, p, x * inv_dt)
        f = q_trial - 3.0 * mu * x - h * g * th
        if abs(f) <= REL_TOL * q_trial:
            done = True
            break
        if f > 0.0:
            lo = x
        else:
            hi = x
        if hi - lo <= 1e-15 * hi:
            done = True
            break
        df = -3.0 * mu - (dh * g + h * dg * inv_dt) * th
        if not (df < 0.0 and math.isfinite(df)):
            x = 0.5 * (lo + hi)
        elif log_newton:
            x = x * math.exp(max(-50.0, min(50.0, -f / (x * df))))
        else:
            x = x - f / df
    if not done:  # (h, g) belong to the last iterate otherwise
        h, _ = hardening(law, p, eps_n + x)
        g, _ = rate_factor(law, p, x * inv_dt)
    return x, 0.5 * (h0 + h) * g * th * x, x * inv_dt


@njit(fastmath=_FM)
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
        dg, w, rate = return_map(law, params, q, mu, eps_n, state[i, 5], dt, state[i, 6])
        plastic = dg > 0.0
        if plastic:
            s = 1.0 - 3.0 * mu * dg / q
            d1 *= s
            d2 *= s
            d3 *= s
            wp += volume[i] * w
            state[i, 4] = eps_n + dg
            state[i, 5] += heat * w
        state[i, 6] = rate
        e_total += volume[i] * hencky_commit(F, P, sigma, state, i, K, mu, cs, sn, mean,
                                             d1, d2, d3, plastic)
    energy[4] += wp
    return e_total
