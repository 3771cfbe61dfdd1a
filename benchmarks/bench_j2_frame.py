"""The J2 Hencky update before and after issue 12 (principal frame without atan2/cos/sin), on
the same arrays in one process: the stress kernel alone and the whole Mode H step. Since the
vectorised update (models/j2_blocks.py) "new" is the scalar update it replaced
(plasticity.j2_hencky_stress_scalar), and the step module is the engine's with the legacy kernel
in place of the vectorised one (so "whole step" compares legacy against vectorised).

The Taylor bar of examples/taylor_bar.toml at ``--across`` columns is stepped 3 us into the
impact (plastic). ``LEGACY_*`` below are verbatim copies of models/plasticity.py at commit
2ff9e65 (atan2 for the principal angle, cos and sin of it, a division per component). The
script checks that both give P, sigma and the plastic state to round-off (1e-13 relative to the
largest entry), then times, interleaved, the stress kernel alone (ns per element) and the whole
step of the generated module against the same module with the legacy update imported in its
place (ns per element-step); minimum of ``--repeat`` samples, load average printed.

    NUMBA_NUM_THREADS=1 python benchmarks/bench_j2_frame.py [--across 24] [--repeat 25]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from numba import njit

from impactdem.models.plasticity import _FM
from impactdem.models.plasticity import j2_hencky_stress_scalar as j2_hencky_stress

ROOT = Path(__file__).resolve().parents[1]


@njit(fastmath=_FM, inline="always")  # noqa: N802 (verbatim copy, release 2ff9e65)
def LEGACY_hencky_trial(F, state, i):
    """Trial elastic Hencky strain of element ``i`` in the principal frame of the in-plane part.

    Returns (cs, sn, mean, d1, d2, d3): cos/sin of the principal angle, tr(e)/3 and the
    deviatoric principal logarithmic strains (in-plane 1, 2 and out-of-plane 3) [1].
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
    d = math.sqrt(0.25 * (b00 - b11) ** 2 + b01 * b01)
    th = 0.5 * math.atan2(2.0 * b01, b00 - b11)
    e1 = 0.5 * math.log(m + d)
    e2 = 0.5 * math.log(m - d)
    e3 = 0.5 * math.log(btt)
    mean = (e1 + e2 + e3) / 3.0
    return math.cos(th), math.sin(th), mean, e1 - mean, e2 - mean, e3 - mean


@njit(fastmath=_FM, inline="always")  # noqa: N802 (verbatim copy, release 2ff9e65)
def LEGACY_hencky_commit(F, P, sigma, state, i, K, mu, cs, sn, mean, d1, d2, d3,  # noqa: N802
                         plastic):
    """Write P and sigma of element ``i`` from the (returned) elastic strain; if ``plastic``,
    also the new C_p^-1 = F^-1 b_e F^-T into state[i, :4]. Returns the stored energy density
    mu |dev e|^2 + K/2 tr(e)^2 [J/m^3]."""
    f00 = F[i, 0, 0]
    f01 = F[i, 0, 1]
    f10 = F[i, 1, 0]
    f11 = F[i, 1, 1]
    ftt = F[i, 2, 2]
    det = f00 * f11 - f01 * f10
    if plastic:
        l1 = math.exp(2.0 * (mean + d1))
        l2 = math.exp(2.0 * (mean + d2))
        n00 = l1 * cs * cs + l2 * sn * sn
        n11 = l1 * sn * sn + l2 * cs * cs
        n01 = (l1 - l2) * cs * sn
        i00 = f11 / det
        i01 = -f01 / det
        i10 = -f10 / det
        i11 = f00 / det
        g00 = i00 * n00 + i01 * n01
        g01 = i00 * n01 + i01 * n11
        g10 = i10 * n00 + i11 * n01
        g11 = i10 * n01 + i11 * n11
        state[i, 0] = g00 * i00 + g01 * i01
        state[i, 1] = g10 * i10 + g11 * i11
        state[i, 2] = g00 * i10 + g01 * i11
        state[i, 3] = math.exp(2.0 * (mean + d3)) / (ftt * ftt)
    tr = 3.0 * mean
    p = K * tr
    t1 = p + 2.0 * mu * d1
    t2 = p + 2.0 * mu * d2
    t3 = p + 2.0 * mu * d3
    t00 = t1 * cs * cs + t2 * sn * sn
    t11 = t1 * sn * sn + t2 * cs * cs
    t01 = (t1 - t2) * cs * sn
    # P = tau F^-T
    P[i, 0, 0] = (t00 * f11 - t01 * f01) / det
    P[i, 0, 1] = (-t00 * f10 + t01 * f00) / det
    P[i, 1, 0] = (t01 * f11 - t11 * f01) / det
    P[i, 1, 1] = (-t01 * f10 + t11 * f00) / det
    P[i, 2, 2] = t3 / ftt
    J = det * ftt
    sigma[i, 0] = t00 / J
    sigma[i, 1] = t11 / J
    sigma[i, 2] = t01 / J
    sigma[i, 3] = t3 / J
    return mu * (d1 * d1 + d2 * d2 + d3 * d3) + 0.5 * K * tr * tr


@njit(cache=True, fastmath=_FM)  # noqa: N802 (verbatim copy, release 2ff9e65)
def LEGACY_j2_hencky_stress(F, P, sigma, state, volume, energy, params):
    """Stress update of every element; returns the stored elastic energy [J].

    params: bulk modulus K, shear modulus mu, yield stress, plastic modulus H [Pa].
    Adds the plastic work of this update to energy[4]. Element-parallel (the parallel variant
    sums the energies per thread: equal to the serial sums to round-off).
    """
    K = params[0]
    mu = params[1]
    y0 = params[2]
    H = params[3]
    e_total = 0.0
    wp = 0.0
    for i in range(F.shape[0]):
        cs, sn, mean, d1, d2, d3 = LEGACY_hencky_trial(F, state, i)
        q = 2.0 * mu * math.sqrt(1.5 * (d1 * d1 + d2 * d2 + d3 * d3))
        eps_p = state[i, 4]
        yld = y0 + H * eps_p
        plastic = q > yld
        if plastic:
            dg = (q - yld) / (3.0 * mu + H)
            s = 1.0 - 3.0 * mu * dg / q
            d1 *= s
            d2 *= s
            d3 *= s
            wp += volume[i] * dg * (yld + 0.5 * H * dg)
            state[i, 4] = eps_p + dg
        e_total += volume[i] * LEGACY_hencky_commit(F, P, sigma, state, i, K, mu, cs, sn, mean,
                                             d1, d2, d3, plastic)
    energy[4] += wp
    return e_total


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--across", type=int, default=24)
    ap.add_argument("--repeat", type=int, default=25)
    ap.add_argument("--steps", type=int, default=60)
    opt = ap.parse_args()
    print(f"load average before: {os.getloadavg()}")
    # the step module's legacy variant imports LEGACY_j2_hencky_stress from this file
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_j2_vector import NEW, compare

    compare(opt, {"new": j2_hencky_stress, "legacy": LEGACY_j2_hencky_stress},
            (NEW.replace(" as k", " as k1"),
             "from bench_j2_frame import LEGACY_j2_hencky_stress as k1"),
            "impactdem_step_legacy_j2", 1e-13)
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
