"""The J2 Hencky stress update vectorised across elements (docs/theory.md §6.1).

The same update as :func:`impactdem.models.plasticity.j2_hencky_stress_scalar` (trial b_e,
principal logarithmic strains, radial return, commit of P, sigma and C_p^-1; theory §6), written
so that LLVM vectorises the element loop: elements are processed in blocks of ``BLOCK``; a block's
inputs are copied into rows of a scratch array (structure of arrays), one branch-free loop
(selects, not branches; :mod:`.vector_math`'s log/exp instead of libm calls;
``error_model="numpy"`` so divisions carry no zero test) computes every output row, and a last
loop writes P, sigma and the state back. Elastic elements keep their state bit for bit (the
plastic commit is selected, not applied with a unit scaling).

An element whose b_e eigenvalues lie outside [√2/4, 2√2] (elastic stretches beyond ±40 %, or
NaN/Inf) is recomputed with the scalar libm path, so the result is right for any input and NaN
still reaches the health check.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .plasticity import _FM, _scalar_element
from .vector_math import exp_small, log_in_range, log_near1

BLOCK = 128
"""Elements per block: the scratch (30 rows x BLOCK doubles = 30 kB) stays in the L1 cache."""

_NROW = 30


@njit(cache=True, fastmath=_FM)
def _libm_element(F, P, sigma, state, volume, i, K, mu, y0, H):
    """The scalar update of one element (libm log/exp): the fall-back outside the vector range
    (a separate function, not inlined into the block)."""
    return _scalar_element(F, P, sigma, state, volume, i, K, mu, y0, H)


_VFM = {"nsz", "contract"}  # no reassoc / arcp: the fdlibm evaluation order is kept (§6.1)


@njit(cache=True, fastmath=_VFM, error_model="numpy")
def _block(F, P, sigma, state, volume, i0, i1, K, mu, y0, H):
    """Update elements i0 .. i1-1 through a scratch ``w`` (_NROW, BLOCK); returns
    (stored energy, plastic work) [J] of the block. Not inlined into the drivers: inlined, the
    default Taylor bar's cold set-up took 22.5 s (the step compiling it) against 8.2 s."""
    w = np.empty((_NROW, BLOCK))  # its own: LLVM then knows it aliases nothing (vectorises)
    nb = i1 - i0
    r3muH = 1.0 / (3.0 * mu + H)
    ui0 = np.uint64(i0)  # unsigned element indices: no wraparound test per access
    for j in range(nb):  # gather into rows (structure of arrays)
        i = ui0 + np.uint64(j)
        w[0, j] = F[i, 0, 0]
        w[1, j] = F[i, 0, 1]
        w[2, j] = F[i, 1, 0]
        w[3, j] = F[i, 1, 1]
        w[4, j] = F[i, 2, 2]
        w[5, j] = state[i, 0]
        w[6, j] = state[i, 1]
        w[7, j] = state[i, 2]
        w[8, j] = state[i, 3]
        w[9, j] = state[i, 4]
        w[10, j] = volume[i]
    nbad = 0
    for j in range(nb):  # branch-free: LLVM vectorises this loop
        f00 = w[0, j]
        f01 = w[1, j]
        f10 = w[2, j]
        f11 = w[3, j]
        ftt = w[4, j]
        c00 = w[5, j]
        c11 = w[6, j]
        c01 = w[7, j]
        ctt = w[8, j]
        eps_p = w[9, j]
        # trial b_e = F Cp^-1 F^T (in-plane) and hoop component (as hencky_trial)
        a00 = f00 * c00 + f01 * c01
        a01 = f00 * c01 + f01 * c11
        a10 = f10 * c00 + f11 * c01
        a11 = f10 * c01 + f11 * c11
        b00 = a00 * f00 + a01 * f01
        b11 = a10 * f10 + a11 * f11
        b01 = a00 * f10 + a01 * f11
        btt = ftt * ftt * ctt
        m = 0.5 * (b00 + b11)
        h = 0.5 * (b00 - b11)
        d = math.sqrt(h * h + b01 * b01)
        iso = d > 0.0
        rd = 1.0 / d
        c2 = h * rd if iso else 1.0
        s2 = b01 * rd if iso else 0.0
        x1 = m + d
        x2 = m - d
        ok = log_in_range(x1) & log_in_range(x2) & log_in_range(btt)
        nbad += 0 if ok else 1
        e1 = 0.5 * log_near1(x1)
        e2 = 0.5 * log_near1(x2)
        e3 = 0.5 * log_near1(btt)
        mean = (e1 + e2 + e3) / 3.0
        d1 = e1 - mean
        d2 = e2 - mean
        d3 = e3 - mean
        # radial return (as j2_hencky_stress_scalar)
        q = 2.0 * mu * math.sqrt(1.5 * (d1 * d1 + d2 * d2 + d3 * d3))
        yld = y0 + H * eps_p
        plastic = q > yld
        dg = (q - yld) * r3muH if plastic else 0.0
        s = 1.0 - 3.0 * mu * dg / q
        d1 = d1 * s if plastic else d1
        d2 = d2 * s if plastic else d2
        d3 = d3 * s if plastic else d3
        w[29, j] = w[10, j] * dg * (yld + 0.5 * H * dg) if plastic else 0.0
        w[24, j] = eps_p + dg if plastic else eps_p
        # commit (as hencky_commit)
        det = f00 * f11 - f01 * f10
        rj = 1.0 / (det * ftt)  # one division for 1/det and 1/F_tt
        idet = ftt * rj
        iftt = det * rj
        cc = 0.5 * (1.0 + c2)
        ss = 0.5 * (1.0 - c2)
        cs = 0.5 * s2
        l1 = exp_small(2.0 * (mean + d1))
        l2 = exp_small(2.0 * (mean + d2))
        # the return keeps tr(e): l1 l2 l3 = det b_e = x1 x2 btt (one exp fewer, 1 ns)
        l3 = (x1 * x2 * btt) / (l1 * l2)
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
        w[20, j] = g00 * i00 + g01 * i01 if plastic else c00
        w[21, j] = g10 * i10 + g11 * i11 if plastic else c11
        w[22, j] = g00 * i10 + g01 * i11 if plastic else c01
        w[23, j] = l3 * (iftt * iftt) if plastic else ctt
        tr = 3.0 * mean
        p = K * tr
        t1 = p + 2.0 * mu * d1
        t2 = p + 2.0 * mu * d2
        t3 = p + 2.0 * mu * d3
        t00 = t1 * cc + t2 * ss
        t11 = t1 * ss + t2 * cc
        t01 = (t1 - t2) * cs
        w[11, j] = (t00 * f11 - t01 * f01) * idet
        w[12, j] = (-t00 * f10 + t01 * f00) * idet
        w[13, j] = (t01 * f11 - t11 * f01) * idet
        w[14, j] = (-t01 * f10 + t11 * f00) * idet
        w[15, j] = t3 * iftt
        iJ = idet * iftt
        w[16, j] = t00 * iJ
        w[17, j] = t11 * iJ
        w[18, j] = t01 * iJ
        w[19, j] = t3 * iJ
        w[25, j] = w[10, j] * (mu * (d1 * d1 + d2 * d2 + d3 * d3) + 0.5 * K * tr * tr)
        w[26, j] = 1.0 if ok else 0.0
    e_total = 0.0
    wp = 0.0
    for j in range(nb):  # scatter back
        i = ui0 + np.uint64(j)
        if w[26, j] == 0.0:  # out of the vector log's range (or NaN): libm path
            e, dw = _libm_element(F, P, sigma, state, volume, i0 + j, K, mu, y0, H)
            e_total += e
            wp += dw
            continue
        P[i, 0, 0] = w[11, j]
        P[i, 0, 1] = w[12, j]
        P[i, 1, 0] = w[13, j]
        P[i, 1, 1] = w[14, j]
        P[i, 2, 2] = w[15, j]
        sigma[i, 0] = w[16, j]
        sigma[i, 1] = w[17, j]
        sigma[i, 2] = w[18, j]
        sigma[i, 3] = w[19, j]
        state[i, 0] = w[20, j]
        state[i, 1] = w[21, j]
        state[i, 2] = w[22, j]
        state[i, 3] = w[23, j]
        state[i, 4] = w[24, j]
        e_total += w[25, j]
        wp += w[29, j]
    return e_total, wp


@njit(cache=True, fastmath=_VFM, error_model="numpy")
def j2_hencky_stress(F, P, sigma, state, volume, energy, params):
    """Stress update of every element (vectorised, blocks of :data:`BLOCK`); returns the stored
    elastic energy [J] and adds the plastic work [J] to energy[4].

    params: bulk modulus K, shear modulus mu, yield stress, plastic modulus H [Pa].
    """
    n = F.shape[0]
    e_total = 0.0
    wp = 0.0
    for i0 in range(0, n, BLOCK):
        e, dw = _block(F, P, sigma, state, volume, i0, min(i0 + BLOCK, n), params[0], params[1],
                       params[2], params[3])
        e_total += e
        wp += dw
    energy[4] += wp
    return e_total


#: the variant the parallel step module calls (engine/codegen.py); compiled into the cached step
@njit(fastmath=_VFM, error_model="numpy", parallel=True)
def j2_hencky_stress_parallel(F, P, sigma, state, volume, energy, params):
    """:func:`j2_hencky_stress` with the blocks on the threads (a scratch per block); the
    energies are summed per thread (equal to the serial sums to round-off); P, sigma and state
    do not depend on the thread count."""
    n = F.shape[0]
    nblock = (n + BLOCK - 1) // BLOCK
    e_total = 0.0
    wp = 0.0
    for b in prange(nblock):
        i0 = b * BLOCK
        e, dw = _block(F, P, sigma, state, volume, i0, min(i0 + BLOCK, n), params[0], params[1],
                       params[2], params[3])
        e_total += e
        wp += dw
    energy[4] += wp
    return e_total
