"""Axisymmetric explicit finite-element reference solver for the Taylor bar impact.

This is the independent "oracle" the DEM engine is validated against: a textbook
updated-Lagrangian method (Belytschko, Liu & Moran, *Nonlinear Finite Elements*,
ch. 4-6; Wilkins' HEMP for the Taylor problem), deliberately sharing no code with
the DEM engine.

Method (SI units throughout)
----------------------------
* Regular ``n_radial x n_axial`` mesh of bilinear quads on ``0<=r<=R0``,
  ``z0<=z<=z0+L0``; axis at ``r=0``.
* 2x2 Gauss integration; ``D_tt = v_r/r`` at the Gauss point; **mean
  dilatation** (the volumetric rate at every Gauss point is replaced by the
  ``2 pi r``-volume-weighted element average), which removes volumetric locking
  for isochoric plastic flow. The consistent internal force then uses the
  Gauss stresses with their pressure replaced by the element's volume-averaged
  pressure, so the discrete internal power is exactly ``sum sigma:D_bar dV``.
* Cauchy stress (rr, zz, tt, rz) per Gauss point, hypoelastic with the Jaumann
  rate (Hughes-Winget rotation by ``~W_rz dt`` in the r-z plane), isotropic elasticity,
  J2 radial return with linear isotropic hardening, or (``FEConfig.johnson_cook``) the
  Johnson-Cook law (backward-difference plastic rate, adiabatic heating per Gauss point).
* Internal force ``f = int B^T sigma 2 pi r dA`` including the hoop term
  ``(N_a/r) sigma_tt``; row-sum lumped mass with ``2 pi r`` weighting.
* Central differences with ``dt = safety * min_e(A_e/d_max)/c_L`` recomputed each
  step from the current geometry (``d_max`` = longest element diagonal); the
  rate of deformation uses the mid-step geometry, forces the end-of-step one.
* Observables: ``length_m`` is the length of the body itself, ``max z - min z`` (the DEM's
  convention), not ``max z``, which includes the gap once the bar has rebounded off the wall
  (``bottom_z_m``); ``max_radius_m`` is the largest node radius.
* Axis: ``v_r = 0``. Rigid frictionless wall at ``z=0`` imposed kinematically:
  after the velocity update ``v_z >= -z/dt``. The kinetic energy the clamp removes
  (a lumped-mass artefact, ~``1/(2 n_axial)`` of KE0 at first touch) is booked as
  ``wall_loss`` (central-difference work of the clamp impulse, zero for nodes
  resting on the wall) so the energy balance can be closed.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numba import njit

__all__ = ["FEConfig", "FEResult", "JohnsonCookLaw", "run_taylor_fe", "build_mesh",
           "lumped_mass"]

# Fast-math without 'nnan'/'ninf': infinities are used (elastic yield stress, initial minima).
_FM = {"nsz", "arcp", "contract", "afn", "reassoc"}
_G = 1.0 / math.sqrt(3.0)
_XI_A = np.array([-1.0, 1.0, 1.0, -1.0])
_ETA_A = np.array([-1.0, -1.0, 1.0, 1.0])
_XI_G = np.array([-_G, _G, _G, -_G])
_ETA_G = np.array([-_G, -_G, _G, _G])
# Shape functions and parent derivatives at the Gauss points, [gauss, node].
_N = 0.25 * (1 + np.outer(_XI_G, _XI_A)) * (1 + np.outer(_ETA_G, _ETA_A))
_DN_XI = 0.25 * _XI_A[None, :] * (1 + np.outer(_ETA_G, _ETA_A))
_DN_ETA = 0.25 * _ETA_A[None, :] * (1 + np.outer(_XI_G, _XI_A))


@dataclass(frozen=True)
class JohnsonCookLaw:
    """Johnson-Cook flow stress with adiabatic heating for the FE reference (SI units; defaults:
    OFHC copper, Johnson & Cook 1983). Written here independently of any plugin.

    sigma_y = (A + B eps_p^n)(1 + C ln(eps_p_dot/eps0_dot))(1 - T*^m), rate factor 1 below
    eps0_dot, T* = (T - T_room)/(T_melt - T_room) in [0, 1]; dT = beta dW_p/(rho c_p) per Gauss
    point with the flow stress at the start-of-step temperature (rho the initial density: the
    elastic volume change, < 1 %, is neglected in the heat capacity per volume).
    """

    A: float = 90e6
    B: float = 292e6
    n: float = 0.31
    C: float = 0.025
    reference_strain_rate: float = 1.0
    m: float = 1.09
    room_temperature: float = 298.0
    melting_temperature: float = 1356.0
    heat_capacity: float = 383.0
    taylor_quinney: float = 0.9

    def law_array(self, density: float) -> np.ndarray:
        return np.array([1.0, self.A, self.B, self.n, self.C, self.reference_strain_rate,
                         self.m, self.room_temperature, self.melting_temperature, density,
                         self.heat_capacity, self.taylor_quinney])


@dataclass(frozen=True)
class FEConfig:
    """Taylor-bar problem and discretisation (defaults: Wilkins-Guinan copper, 227 m/s)."""

    radius_m: float = 3.2e-3
    length_m: float = 32.4e-3
    velocity_m_s: float = 227.0
    density: float = 8930.0
    youngs_modulus: float = 117e9
    poisson_ratio: float = 0.35
    yield_stress: float = 400e6
    tangent_modulus: float = 100e6  #: uniaxial elastic-plastic slope E_t
    plastic_modulus: float | None = None  #: H; overrides tangent_modulus if given
    elastic: bool = False  #: if True, never yield
    johnson_cook: JohnsonCookLaw | None = None  #: if given, replaces the linear-hardening law
    gap_m: float = 0.0  #: initial distance between bar end and wall
    end_time: float = 80e-6
    n_radial: int = 8
    n_axial: int = 80
    dt_safety: float = 0.5
    max_steps: int = 5_000_000

    @property
    def hardening_modulus(self) -> float:
        """Plastic modulus H = E E_t / (E - E_t) [Pa]."""
        if self.plastic_modulus is not None:
            return self.plastic_modulus
        E, Et = self.youngs_modulus, self.tangent_modulus
        return E * Et / (E - Et)

    @property
    def lame(self) -> tuple[float, float]:
        """(lambda, mu) [Pa]."""
        E, nu = self.youngs_modulus, self.poisson_ratio
        return E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))

    @property
    def bar_wave_speed(self) -> float:
        """c0 = sqrt(E/rho) [m/s]."""
        return math.sqrt(self.youngs_modulus / self.density)

    @property
    def dilatational_wave_speed(self) -> float:
        """c_L = sqrt((K + 4G/3)/rho) = sqrt((lambda + 2 mu)/rho) [m/s]."""
        lam, mu = self.lame
        return math.sqrt((lam + 2 * mu) / self.density)


@dataclass(frozen=True)
class FEResult:
    """Output of :func:`run_taylor_fe`. Node arrays are shaped (n_axial+1, n_radial+1)."""

    config: FEConfig
    r: np.ndarray  #: final node radii [m]
    z: np.ndarray  #: final node heights [m]
    length_m: float  #: L_f = max z - min z, the length of the body itself [m]
    top_z_m: float  #: max z (L_f plus the rebound gap once the bar has left the wall) [m]
    bottom_z_m: float  #: min z, the rebound gap (0 while the bar touches the wall) [m]
    max_radius_m: float  #: max r over all nodes [m]
    profile_r: np.ndarray  #: outer-surface node radii, bottom to top [m]
    profile_z: np.ndarray  #: outer-surface node heights [m]
    eps_p: np.ndarray  #: equivalent plastic strain, (n_elem, 4 Gauss points)
    temperature: np.ndarray  #: Gauss-point temperature [K] (Johnson-Cook; 0 otherwise)
    max_plastic_strain: float
    times: np.ndarray  #: frame times [s]
    kinetic: np.ndarray  #: kinetic energy [J]
    elastic: np.ndarray  #: elastic strain energy 1/2 sigma:C^-1:sigma dV [J]
    plastic: np.ndarray  #: plastic work int sigma_y d eps_p dV [J]
    internal_work: np.ndarray  #: int sigma:D dV dt (should be ~ elastic + plastic) [J]
    wall_loss: np.ndarray  #: KE removed by the kinematic wall clamp [J]
    mean_velocity_z: np.ndarray  #: momentum / mass [m/s]
    last_contact_time: float  #: last time any node was held by the wall [s]
    n_steps: int
    wall_time_s: float
    kinetic0: float  #: initial kinetic energy KE0 [J]

    @property
    def energy_error(self) -> np.ndarray:
        """(KE0 - KE - W_e - W_p - W_wall)/KE0 per frame (constitutive energies)."""
        return (
            self.kinetic0 - self.kinetic - self.elastic - self.plastic - self.wall_loss
        ) / self.kinetic0

    @property
    def raw_energy_error(self) -> np.ndarray:
        """(KE0 - KE - W_e - W_p)/KE0 per frame: includes the wall-clamp loss (~1/(2 n_axial))."""
        return (self.kinetic0 - self.kinetic - self.elastic - self.plastic) / self.kinetic0

    @property
    def work_error(self) -> np.ndarray:
        """(KE0 - KE - W_int - W_wall)/KE0 per frame (integrator consistency)."""
        return (self.kinetic0 - self.kinetic - self.internal_work - self.wall_loss) / self.kinetic0


def build_mesh(radius, length, nr, nz, z0=0.0):
    """Regular grid: returns node r, z (flat, index j*(nr+1)+i) and CCW connectivity (ne, 4)."""
    rr, zz = np.meshgrid(np.linspace(0.0, radius, nr + 1), z0 + np.linspace(0.0, length, nz + 1))
    i, j = np.meshgrid(np.arange(nr), np.arange(nz))
    n0 = (j * (nr + 1) + i).ravel()
    conn = np.stack([n0, n0 + 1, n0 + nr + 2, n0 + nr + 1], axis=1).astype(np.int64)
    return rr.ravel().copy(), zz.ravel().copy(), conn


@njit(cache=True, fastmath=_FM)
def _elem_geom(re, ze, Ng, dNxi, dNeta, dNdr, dNdz, rg, dv):
    """Fill dN/dr, dN/dz [gauss, node], Gauss radii rg, volumes 2 pi r detJ; return min detJ."""
    detmin = np.inf
    for g in range(4):
        rx = ry = zx = zy = rr = 0.0
        for a in range(4):
            rx += dNxi[g, a] * re[a]
            ry += dNeta[g, a] * re[a]
            zx += dNxi[g, a] * ze[a]
            zy += dNeta[g, a] * ze[a]
            rr += Ng[g, a] * re[a]
        det = rx * zy - ry * zx
        inv = 1.0 / det
        for a in range(4):
            dNdr[g, a] = (dNxi[g, a] * zy - dNeta[g, a] * zx) * inv
            dNdz[g, a] = (dNeta[g, a] * rx - dNxi[g, a] * ry) * inv
        rg[g] = rr
        dv[g] = 2.0 * math.pi * rr * det
        detmin = min(detmin, det)
    return detmin


@njit(cache=True, fastmath=_FM)
def _forces(r, z, conn, sig, Ng, dNxi, dNeta, fr, fz):
    """Internal forces (stored as -f_int in fr, fz); returns min A_e/d_max (<0 if inverted)."""
    fr[:] = 0.0
    fz[:] = 0.0
    re, ze, rg, dv = np.empty(4), np.empty(4), np.empty(4), np.empty(4)
    dNdr, dNdz = np.empty((4, 4)), np.empty((4, 4))
    lmin = np.inf
    for e in range(conn.shape[0]):
        for a in range(4):
            re[a] = r[conn[e, a]]
            ze[a] = z[conn[e, a]]
        area = 0.5 * ((re[2] - re[0]) * (ze[3] - ze[1]) - (re[3] - re[1]) * (ze[2] - ze[0]))
        dmax = max(
            math.hypot(re[2] - re[0], ze[2] - ze[0]), math.hypot(re[3] - re[1], ze[3] - ze[1])
        )
        lmin = min(lmin, area / dmax)
        if _elem_geom(re, ze, Ng, dNxi, dNeta, dNdr, dNdz, rg, dv) <= 0.0:
            return -1.0
        vol = 0.0
        pbar = 0.0
        for g in range(4):  # element volume-averaged pressure (mean dilatation)
            vol += dv[g]
            pbar += dv[g] * (sig[e, g, 0] + sig[e, g, 1] + sig[e, g, 2])
        pbar /= 3.0 * vol
        for g in range(4):
            dp = pbar - (sig[e, g, 0] + sig[e, g, 1] + sig[e, g, 2]) / 3.0
            srr = (sig[e, g, 0] + dp) * dv[g]
            szz = (sig[e, g, 1] + dp) * dv[g]
            stt = (sig[e, g, 2] + dp) * dv[g] / rg[g]
            srz = sig[e, g, 3] * dv[g]
            for a in range(4):
                n = conn[e, a]
                fr[n] -= dNdr[g, a] * srr + dNdz[g, a] * srz + Ng[g, a] * stt
                fz[n] -= dNdr[g, a] * srz + dNdz[g, a] * szz
    return lmin


_LINEAR = np.zeros(1)


@njit(cache=True, fastmath=_FM)
def _jc_flow(law, eps, rate, temp):
    """Johnson-Cook flow stress and its derivative in the plastic increment at step dt folded
    in by the caller: returns (sigma_y, d sigma_y/d eps, d sigma_y/d rate) [Pa, Pa, Pa s].

    law = [1, A, B, n, C, eps0_dot, m, T_room, T_melt, rho, c_p, beta] (SI units)."""
    A, B, n, C, e0, m, tr, tm = law[1], law[2], law[3], law[4], law[5], law[6], law[7], law[8]
    if eps > 0.0:
        h = A + B * eps ** n
        dh = n * B * eps ** (n - 1.0)
    else:
        h = A
        dh = B if n == 1.0 else 1e30 * B
    if rate > e0:
        g = 1.0 + C * math.log(rate / e0)
        dg = C / rate
    else:
        g = 1.0
        dg = 0.0
    ts = (temp - tr) / (tm - tr)
    th = 1.0 if ts <= 0.0 else (0.0 if ts >= 1.0 else 1.0 - ts ** m)
    return h * g * th, dh * g * th, h * dg * th


@njit(cache=True, fastmath=_FM)
def _jc_return(law, q, mu, eps, temp, dt):
    """Radial return for Johnson-Cook at fixed (start-of-step) temperature: the increment dep
    with q - 3 mu dep = sigma_y(eps + dep, dep/dt, T), by Newton kept inside the bracket
    [0, q/(3 mu)] (bisection when it leaves it). Returns (dep, plastic work density [J/m^3],
    trapezoidal in the flow stress)."""
    s0 = _jc_flow(law, eps, 0.0, temp)[0]
    if q <= s0:
        return 0.0, 0.0
    lo, hi = 0.0, q / (3.0 * mu)
    x = (q - s0) / (3.0 * mu)
    for _ in range(100):
        if x <= lo or x >= hi:
            x = 0.5 * (lo + hi)
        s, ds, dr = _jc_flow(law, eps + x, x / dt, temp)
        f = q - 3.0 * mu * x - s
        if f > 0.0:
            lo = x
        else:
            hi = x
        if abs(f) < 1e-12 * q or hi - lo < 1e-16 * hi:
            break
        x -= f / (-3.0 * mu - ds - dr / dt)
    rate = x / dt
    w = 0.5 * (_jc_flow(law, eps, rate, temp)[0] + _jc_flow(law, eps + x, rate, temp)[0]) * x
    return x, w


@njit(cache=True, fastmath=_FM)
def _stress_update(r, z, vr, vz, conn, sig, eps_p, Ng, dNxi, dNeta, dt, lam, mu, sy0, hard):
    """Jaumann/J2 update of sig, eps_p over dt on geometry (r, z); returns (dW_p, dW_int) [J]."""
    return _stress_update_law(r, z, vr, vz, conn, sig, eps_p, Ng, dNxi, dNeta, dt, lam, mu, sy0,
                              hard, _LINEAR, np.zeros_like(eps_p))


@njit(cache=True, fastmath=_FM)
def _stress_update_law(r, z, vr, vz, conn, sig, eps_p, Ng, dNxi, dNeta, dt, lam, mu, sy0, hard,
                       law, temp):
    """:func:`_stress_update` with the yield law ``law`` (``_LINEAR`` or a Johnson-Cook
    array, see :func:`_jc_flow`) and the Gauss-point temperatures ``temp`` [K] (updated)."""
    re, ze, rg, dv = np.empty(4), np.empty(4), np.empty(4), np.empty(4)
    ve, we, w = np.empty(4), np.empty(4), np.empty(4)
    dNdr, dNdz, d = np.empty((4, 4)), np.empty((4, 4)), np.empty((4, 4))
    wp = 0.0
    wint = 0.0
    for e in range(conn.shape[0]):
        for a in range(4):
            n = conn[e, a]
            re[a] = r[n]
            ze[a] = z[n]
            ve[a] = vr[n]
            we[a] = vz[n]
        _elem_geom(re, ze, Ng, dNxi, dNeta, dNdr, dNdz, rg, dv)
        vol = 0.0
        dbar = 0.0
        for g in range(4):
            lrr = lzz = lrz = lzr = vtt = 0.0
            for a in range(4):
                lrr += dNdr[g, a] * ve[a]
                lrz += dNdz[g, a] * ve[a]
                lzr += dNdr[g, a] * we[a]
                lzz += dNdz[g, a] * we[a]
                vtt += Ng[g, a] * ve[a]
            d[g, 0] = lrr
            d[g, 1] = lzz
            d[g, 2] = vtt / rg[g]
            d[g, 3] = 0.5 * (lrz + lzr)
            w[g] = 0.5 * (lrz - lzr)
            vol += dv[g]
            dbar += (d[g, 0] + d[g, 1] + d[g, 2]) * dv[g]
        dbar /= vol
        for g in range(4):
            dvol = (dbar - d[g, 0] - d[g, 1] - d[g, 2]) / 3.0
            drr = (d[g, 0] + dvol) * dt
            dzz = (d[g, 1] + dvol) * dt
            dtt = (d[g, 2] + dvol) * dt
            drz = d[g, 3] * dt
            # Jaumann: Hughes-Winget (Cayley) rotation, exactly orthogonal, angle ~ W_rz dt.
            h = 0.5 * w[g] * dt
            den = 1.0 / (1.0 + h * h)
            c = (1.0 - h * h) * den
            s = 2.0 * h * den
            a0, b0, d0 = sig[e, g, 0], sig[e, g, 3], sig[e, g, 1]
            srr = c * c * a0 + 2 * c * s * b0 + s * s * d0
            szz = s * s * a0 - 2 * c * s * b0 + c * c * d0
            srz = c * s * (d0 - a0) + (c * c - s * s) * b0
            stt = sig[e, g, 2]
            p0 = srr * drr + szz * dzz + stt * dtt + 2 * srz * drz
            tr = lam * (drr + dzz + dtt)
            srr += tr + 2 * mu * drr
            szz += tr + 2 * mu * dzz
            stt += tr + 2 * mu * dtt
            srz += 2 * mu * drz
            # J2 radial return, linear isotropic hardening.
            p = (srr + szz + stt) / 3.0
            xr, xz, xt = srr - p, szz - p, stt - p
            q = math.sqrt(1.5 * (xr * xr + xz * xz + xt * xt + 2 * srz * srz))
            if law[0] != 0.0:
                dep, wjc = _jc_return(law, q, mu, eps_p[e, g], temp[e, g], dt)
                if dep > 0.0:
                    k = 1.0 - 3 * mu * dep / q
                    xr *= k
                    xz *= k
                    xt *= k
                    srz *= k
                    srr, szz, stt = xr + p, xz + p, xt + p
                    wp += wjc * dv[g]
                    eps_p[e, g] += dep
                    temp[e, g] += law[11] * wjc / (law[9] * law[10])
                fy = -1.0
            else:
                fy = q - (sy0 + hard * eps_p[e, g])
            if fy > 0.0:
                dep = fy / (3 * mu + hard)
                k = 1.0 - 3 * mu * dep / q
                xr *= k
                xz *= k
                xt *= k
                srz *= k
                srr, szz, stt = xr + p, xz + p, xt + p
                wp += (sy0 + hard * (eps_p[e, g] + 0.5 * dep)) * dep * dv[g]
                eps_p[e, g] += dep
            p1 = srr * drr + szz * dzz + stt * dtt + 2 * srz * drz
            wint += 0.5 * (p0 + p1) * dv[g]
            sig[e, g, 0] = srr
            sig[e, g, 1] = szz
            sig[e, g, 2] = stt
            sig[e, g, 3] = srz
    return wp, wint


@njit(cache=True, fastmath=_FM)
def _advance(r, z, vr, vz, mass, axis, fr, fz, conn, sig, eps_p, par, t_target, clock, acc,
             law, temp):
    """Central-difference steps until t >= t_target (node and element arrays updated in place).

    par = [lambda, mu, sigma_y (inf: elastic), H, c_L, dt_safety, max_steps];
    clock (in/out) = [t, previous dt, min_e A_e/d_max at current geometry];
    acc (in/out) = [W_p, W_int, W_wall, last_contact_time, n_steps, status], status 0 ok,
    1 element inverted, 2 max_steps exceeded; law, temp: see :func:`_stress_update_law`.
    """
    lam, mu, sy0, hard = par[0], par[1], par[2], par[3]
    c_l, safety, max_steps = par[4], par[5], par[6]
    t, dt_old, lmin = clock[0], clock[1], clock[2]
    nn = r.shape[0]
    rm, zm = np.empty(nn), np.empty(nn)
    while t < t_target:
        if acc[4] >= max_steps:
            acc[5] = 2.0
            break
        dt = safety * lmin / c_l
        dtv = 0.5 * (dt_old + dt)
        contact = False
        for n in range(nn):
            vz_old = vz[n]
            vr[n] += dtv * fr[n] / mass[n]
            vz[n] += dtv * fz[n] / mass[n]
            if axis[n]:
                vr[n] = 0.0
            vlim = -z[n] / dt  # frictionless rigid wall at z = 0
            if vz[n] < vlim:
                # Central-difference work of the wall impulse m (vlim - vz) on the mean velocity.
                acc[2] -= mass[n] * (vlim - vz[n]) * 0.5 * (vz_old + vlim)
                vz[n] = vlim
                contact = True
            rm[n] = r[n] + 0.5 * dt * vr[n]
            zm[n] = z[n] + 0.5 * dt * vz[n]
            r[n] += dt * vr[n]
            z[n] += dt * vz[n]
            if z[n] < 0.0:
                z[n] = 0.0
        wp, wint = _stress_update_law(
            rm, zm, vr, vz, conn, sig, eps_p, _N, _DN_XI, _DN_ETA, dt, lam, mu, sy0, hard, law,
            temp
        )
        acc[0] += wp
        acc[1] += wint
        lmin = _forces(r, z, conn, sig, _N, _DN_XI, _DN_ETA, fr, fz)
        t += dt
        dt_old = dt
        acc[4] += 1.0
        if contact:
            acc[3] = t
        if lmin <= 0.0:
            acc[5] = 1.0
            break
    clock[0], clock[1], clock[2] = t, dt_old, lmin


@njit(cache=True, fastmath=_FM)
def _elastic_energy(r, z, conn, sig, Ng, dNxi, dNeta, lam, mu):
    """Sum over Gauss points of (p^2/(2K) + s:s/(4 mu)) dV [J]."""
    re, ze, rg, dv = np.empty(4), np.empty(4), np.empty(4), np.empty(4)
    dNdr, dNdz = np.empty((4, 4)), np.empty((4, 4))
    bulk = lam + 2.0 * mu / 3.0
    tot = 0.0
    for e in range(conn.shape[0]):
        for a in range(4):
            re[a] = r[conn[e, a]]
            ze[a] = z[conn[e, a]]
        _elem_geom(re, ze, Ng, dNxi, dNeta, dNdr, dNdz, rg, dv)
        for g in range(4):
            s = sig[e, g]
            p = (s[0] + s[1] + s[2]) / 3.0
            j2 = (s[0] - p) ** 2 + (s[1] - p) ** 2 + (s[2] - p) ** 2 + 2 * s[3] ** 2
            tot += (p * p / (2 * bulk) + j2 / (4 * mu)) * dv[g]
    return tot


def lumped_mass(r, z, conn, density):
    """Row-sum lumped nodal masses m_a = sum_g rho N_a 2 pi r_g detJ_g [kg] (exact total rho V)."""
    mass = np.zeros(r.size)
    dNdr, dNdz, rg, dv = np.empty((4, 4)), np.empty((4, 4)), np.empty(4), np.empty(4)
    for e in range(conn.shape[0]):
        _elem_geom(r[conn[e]], z[conn[e]], _N, _DN_XI, _DN_ETA, dNdr, dNdz, rg, dv)
        np.add.at(mass, conn[e], density * (_N.T @ dv))
    return mass


def run_taylor_fe(config: FEConfig = FEConfig(), n_frames: int = 40) -> FEResult:
    """Run the axisymmetric FE Taylor impact to ``config.end_time``.

    Energies are sampled at ``n_frames + 1`` times (first step reaching each of
    ``linspace(0, end_time, n_frames+1)``). Raises RuntimeError if an element
    inverts or ``max_steps`` is exceeded.
    """
    c = config
    nr, nz = c.n_radial, c.n_axial
    r, z, conn = build_mesh(c.radius_m, c.length_m, nr, nz, c.gap_m)
    nn = r.size
    lam, mu = c.lame
    hard = c.hardening_modulus
    sy0 = np.inf if c.elastic else c.yield_stress
    mass = lumped_mass(r, z, conn, c.density)
    vr = np.zeros(nn)
    vz = np.full(nn, -c.velocity_m_s)
    axis = r == 0.0
    fr, fz = np.zeros(nn), np.zeros(nn)
    sig = np.zeros((conn.shape[0], 4, 4))
    eps_p = np.zeros((conn.shape[0], 4))
    law = _LINEAR if c.johnson_cook is None else c.johnson_cook.law_array(c.density)
    temp = np.full((conn.shape[0], 4), 0.0 if c.johnson_cook is None
                   else c.johnson_cook.room_temperature)
    acc = np.zeros(6)
    ke0 = 0.5 * np.sum(mass * vz**2)

    par = np.array([lam, mu, sy0, hard, c.dilatational_wave_speed, c.dt_safety, c.max_steps])
    clock = np.array([0.0, 0.0, _forces(r, z, conn, sig, _N, _DN_XI, _DN_ETA, fr, fz)])
    targets = np.linspace(0.0, c.end_time, n_frames + 1)
    rows = []
    t0 = time.perf_counter()
    for tt in targets:
        _advance(r, z, vr, vz, mass, axis, fr, fz, conn, sig, eps_p, par, tt, clock, acc,
                 law, temp)
        t, dt_old = clock[0], clock[1]
        if acc[5] != 0.0:
            raise RuntimeError(
                f"FE run aborted at t={t:.3e} s: "
                + ("element inverted" if acc[5] == 1.0 else "max_steps exceeded")
            )
        # Full-step velocity v^n = v^(n-1/2) + dt/2 a^n, with the axis and wall constraints.
        hdt = 0.5 * dt_old
        ur = np.where(axis, 0.0, vr + hdt * fr / mass)
        uz = vz + hdt * fz / mass
        if acc[4] > 0:  # nodes held by the wall have no downward velocity (not at t = 0)
            uz = np.where((z <= 0.0) & (uz < 0.0), 0.0, uz)
        we = _elastic_energy(r, z, conn, sig, _N, _DN_XI, _DN_ETA, lam, mu)
        ke = 0.5 * np.sum(mass * (ur**2 + uz**2))
        rows.append((t, ke, we, acc[0], acc[1], acc[2], np.sum(mass * uz) / mass.sum()))
    wall = time.perf_counter() - t0
    cols = np.array(rows).T
    R, Z = r.reshape(nz + 1, nr + 1), z.reshape(nz + 1, nr + 1)
    return FEResult(
        config=c,
        r=R,
        z=Z,
        length_m=float(z.max() - z.min()),
        top_z_m=float(z.max()),
        bottom_z_m=float(z.min()),
        max_radius_m=float(r.max()),
        profile_r=R[:, -1].copy(),
        profile_z=Z[:, -1].copy(),
        eps_p=eps_p,
        temperature=temp,
        max_plastic_strain=float(eps_p.max()),
        times=cols[0],
        kinetic=cols[1],
        elastic=cols[2],
        plastic=cols[3],
        internal_work=cols[4],
        wall_loss=cols[5],
        mean_velocity_z=cols[6],
        last_contact_time=float(acc[3]),
        n_steps=int(acc[4]),
        wall_time_s=wall,
        kinetic0=float(ke0),
    )
