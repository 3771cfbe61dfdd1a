"""Per-step failure checks (phase ``failure``; docs/theory.md §9). Each clears ``intact[l]``,
records ``break_time[l]`` and ``break_mode[l]`` and returns the number of links it broke."""

from __future__ import annotations

import math

from numba import njit

#: Break-mode codes written to ``break_mode`` (0: intact).
TENSION, COMPRESSION, HOOP = 1, 2, 3


@njit(cache=True)
def _break(l, t, mode, intact, break_time, break_mode):
    intact[l] = 0
    break_time[l] = t
    break_mode[l] = mode


@njit(cache=True)
def virial_stress(x, X, links, intact, link_f, volume, F, sigma, params):
    """Element stress of link-force laws from the link forces (returns 0 breaks):
    sigma_i = sym(sum_l f_l (x) d_l) / (2 V_i), f_l the link's force on its first element and
    d_l = x_j - x_i (both ends get the same term), written as (00, 11, 01, out-of-plane). For an
    affine deformation of the lattice it is the continuum stress the link stiffnesses were
    derived from (docs/theory.md §9). The links carry the plane-strain part; params = (lambda,
    mu [Pa], axisymmetric flag) add what they cannot: in plane strain the out-of-plane stress
    nu (sigma_00 + sigma_11); in axisymmetry the hoop coupling lambda eps_tt on the in-plane
    diagonal and the hoop stress lambda (tr2 + eps_tt) + 2 mu eps_tt, eps_tt = r/r0 - 1, tr2
    from F (small strain, as in the link laws' hoop energy)."""
    sigma[:, :] = 0.0
    for l in range(links.shape[0]):
        if intact[l] == 0:
            continue
        i = links[l, 0]
        j = links[l, 1]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        fx = link_f[l, 0]
        fy = link_f[l, 1]
        # the force on i is (fx, fy) along +d (tension pulls i towards j): f (x) d counts twice
        s00 = fx * dx
        s11 = fy * dy
        s01 = 0.5 * (fx * dy + fy * dx)
        sigma[i, 0] += s00
        sigma[i, 1] += s11
        sigma[i, 2] += s01
        sigma[j, 0] += s00
        sigma[j, 1] += s11
        sigma[j, 2] += s01
    lam = params[0]
    mu = params[1]
    axisym = params[2] > 0.0
    for i in range(sigma.shape[0]):
        c = 0.5 / volume[i]
        sigma[i, 0] *= c
        sigma[i, 1] *= c
        sigma[i, 2] *= c
        if axisym:
            tr = F[i, 0, 0] + F[i, 1, 1] - 2.0
            eth = x[i, 0] / X[i, 0] - 1.0
            sigma[i, 0] += lam * eth
            sigma[i, 1] += lam * eth
            sigma[i, 3] = lam * (tr + eth) + 2.0 * mu * eth
        else:  # plane strain: sigma_zz = nu (sigma_xx + sigma_yy)
            sigma[i, 3] = 0.5 * lam / (lam + mu) * (sigma[i, 0] + sigma[i, 1])
    return 0


@njit(cache=True)
def element_stress_check(t, x, X, links, intact, break_time, break_mode, sigma, free, eptr,
                         elid, strength, params):
    """Stress-based laws (sigma from the element stress update). Compression first: an element
    whose smallest principal Cauchy stress (in-plane pair and the out-of-plane/hoop component)
    is below -sigma_c loses all its links (mode 2). Then tension: a link breaks (mode 1) when the
    normal stress across it, n . ½(sigma_i + sigma_j) . n with n the current link direction,
    exceeds ``strength[l]`` [Pa]. Free elements (no strain fit) carry no stress: a link
    between two free elements breaks when its stretch d/L0 - 1 exceeds the failure strain
    strength[l] / E (params[1] = 1/E), so a crack band of free elements separates as it opens
    (a link from a free to a stressed element keeps the stress criterion: no cascade)."""
    sc = params[0]
    nb = 0
    for i in range(sigma.shape[0]):
        if free[i]:
            continue
        s00 = sigma[i, 0]
        s11 = sigma[i, 1]
        mean = 0.5 * (s00 + s11)
        rad = math.sqrt(0.25 * (s00 - s11) ** 2 + sigma[i, 2] ** 2)
        smin = min(mean - rad, sigma[i, 3])
        if smin < -sc:
            for k in range(eptr[i], eptr[i + 1]):
                l = elid[k]
                if intact[l]:
                    _break(l, t, COMPRESSION, intact, break_time, break_mode)
                    nb += 1
    for l in range(links.shape[0]):
        if intact[l] == 0:
            continue
        i = links[l, 0]
        j = links[l, 1]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        d2 = dx * dx + dy * dy
        if free[i] and free[j]:
            L0 = math.sqrt((X[j, 0] - X[i, 0]) ** 2 + (X[j, 1] - X[i, 1]) ** 2)
            if math.sqrt(d2) / L0 - 1.0 > strength[l] * params[1]:
                _break(l, t, TENSION, intact, break_time, break_mode)
                nb += 1
            continue
        s00 = 0.5 * (sigma[i, 0] + sigma[j, 0])
        s11 = 0.5 * (sigma[i, 1] + sigma[j, 1])
        s01 = 0.5 * (sigma[i, 2] + sigma[j, 2])
        sn = (s00 * dx * dx + 2.0 * s01 * dx * dy + s11 * dy * dy) / d2
        if sn > strength[l]:
            _break(l, t, TENSION, intact, break_time, break_mode)
            nb += 1
    return nb
