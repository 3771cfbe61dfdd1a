"""Taylor (1948) rigid-perfectly-plastic 1D theory of the Taylor test, and the yield-stress
estimators built on it (physics notes §6).

The rear (undeformed) part of length l and speed u decelerates under the yield stress Y,
rho l du/dt = -Y; material crossing the plastic front comes to rest with the engineering strain
e = 1 - A0/A given by the momentum jump rho u^2 / Y = e^2 / (1 - e). With alpha = rho u^2 / Y,
e(alpha) = (-alpha + sqrt(alpha^2 + 4 alpha)) / 2 and dl/l = d alpha / (2 e), so

    ln(l / X) = G(s) = s^2/4 + s sqrt(s^2 + 4)/4 + asinh(s/2),     s = sqrt(alpha),
    L - L1    = X * int_0^{s0} s exp(G(s)) ds,                     s0 = sqrt(rho V^2 / Y),

(the substitution alpha = s^2 removes the 1/sqrt(alpha) singularity: the integrands are smooth
and a 64-point Gauss-Legendre rule is exact to rounding). L: initial length, L1: final length,
X: final length of the undeformed rear part. All quantities SI (m, kg/m^3, m/s, Pa, J).
"""

from __future__ import annotations

import math

import attrs
import numpy as np

_GL_X, _GL_W = np.polynomial.legendre.leggauss(64)


def _G(s):
    """ln(l / X) at s = sqrt(rho u^2 / Y) (closed form of int_0^{s^2} d alpha / (2 e))."""
    return s * s / 4.0 + s * np.sqrt(s * s + 4.0) / 4.0 + np.arcsinh(s / 2.0)


def front_strain(alpha):
    """Engineering strain e of material crossing the plastic front at rho u^2 / Y = alpha."""
    alpha = np.asarray(alpha, dtype=float)
    return 0.5 * (-alpha + np.sqrt(alpha * alpha + 4.0 * alpha))


@attrs.frozen
class TaylorPrediction:
    """Full-theory outcome for a yield stress: final length L1 [m], undeformed length X [m]."""

    yield_stress: float
    final_length_m: float
    undeformed_length_m: float


def full_theory(yield_stress: float, density: float, velocity: float, length: float
                ) -> TaylorPrediction:
    """Taylor's full 1D theory: (L1, X) for Y [Pa], rho [kg/m^3], V [m/s], L [m]."""
    if yield_stress <= 0 or density <= 0 or velocity <= 0 or length <= 0:
        raise ValueError("yield stress, density, velocity and length must be positive")
    s0 = math.sqrt(density * velocity ** 2 / yield_stress)
    X = length * math.exp(-float(_G(s0)))
    s = 0.5 * s0 * (_GL_X + 1.0)
    integral = 0.5 * s0 * float(np.sum(_GL_W * s * np.exp(_G(s))))
    return TaylorPrediction(yield_stress, length - X * integral, X)


def _bisect(f, lo, hi, rel=1e-12):
    flo = f(lo)
    for _ in range(300):
        mid = math.sqrt(lo * hi)
        fm = f(mid)
        if (fm > 0) == (flo > 0):
            lo, flo = mid, fm
        else:
            hi = mid
        if hi / lo - 1.0 < rel:
            break
    return math.sqrt(lo * hi)


def yield_from_final_length(final_length: float, density: float, velocity: float,
                            length: float) -> float:
    """Y [Pa] for which the full theory gives the measured final length L1 (L1 alone).

    L1 increases monotonically with Y from 0 (Y -> 0) to L (Y -> infinity)."""
    if not 0.0 < final_length < length:
        raise ValueError(f"final length {final_length!r} m must lie in (0, L = {length!r} m)")
    q = density * velocity ** 2

    def f(Y):
        return full_theory(Y, density, velocity, length).final_length_m - final_length

    return _bisect(f, q * 1e-3, q * 1e3)


def classical_taylor(final_length: float, undeformed_length: float, density: float,
                     velocity: float, length: float) -> float:
    """Taylor's formula Y = rho V^2 (L - X) / (2 (L - L1) ln(L / X)) [Pa] (constant front
    strain); needs the measured undeformed length X."""
    L, L1, X = length, final_length, undeformed_length
    if not (0.0 < X < L and 0.0 < L1 < L):
        raise ValueError(f"need 0 < X ({X!r}) < L ({L!r}) and 0 < L1 ({L1!r}) < L")
    return density * velocity ** 2 * (L - X) / (2.0 * (L - L1) * math.log(L / X))


def energy_profile(profile_z: np.ndarray, profile_r: np.ndarray, radius: float,
                   density: float, velocity: float, length: float,
                   hardening_modulus: float = 0.0) -> float:
    """Energy (profile) estimate of Y [Pa], an upper estimate: the initial kinetic energy
    KE0 = rho pi R0^2 L V^2 / 2 equals the plastic work of slices of the final profile r(z),
    each at the uniform-radial-flow strain eps = 2 ln(r / R0) (clipped at 0):

        KE0 = int (Y eps + H eps^2 / 2) pi r^2 dz  ->  Y = (KE0 - H/2 I2) / I1.

    It misses the shear and the larger strains at the centre, so it overestimates Y."""
    z = np.asarray(profile_z, float)
    r = np.asarray(profile_r, float)
    o = np.argsort(z)
    z, r = z[o], r[o]
    eps = np.maximum(2.0 * np.log(r / radius), 0.0)
    area = math.pi * r ** 2
    I1 = float(np.trapezoid(eps * area, z))
    I2 = float(np.trapezoid(eps ** 2 * area, z))
    if I1 <= 0.0:
        raise ValueError("the profile shows no plastic spread (r <= R0 everywhere)")
    ke0 = 0.5 * density * math.pi * radius ** 2 * length * velocity ** 2
    return (ke0 - 0.5 * hardening_modulus * I2) / I1


__all__ = ["TaylorPrediction", "classical_taylor", "energy_profile", "front_strain",
           "full_theory", "yield_from_final_length"]
