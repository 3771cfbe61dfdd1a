"""Per-step failure checks of ``max-stress`` on 3D lattices (phase ``failure``; docs/theory.md
§11.7). Stresses are (n, 6) arrays (xx, yy, zz, xy, yz, xz) [Pa], the order of
``mls-stress-3d``'s Cauchy stress; link directions have three components.

The principal rules need the eigenvalues (and, for tension, the eigenvectors) of a symmetric
3 x 3 tensor at every check. :func:`sym_eig3` is a cyclic Jacobi solver: unconditionally
convergent and exact to round-off for repeated eigenvalues (where the analytic trigonometric
solution loses its eigenvectors); a Gershgorin bound skips the solve for every link and element
that is far from its strength (the common case), so the solve runs only near failure.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ...engine.schedule import unpack_rows_schedule
from ..wall_candidates import CHUNKS
from .kernels import COMPRESSION, TENSION, _break_found

#: Jacobi sweeps cap (3 x 3 converges quadratically: 4-6 sweeps to round-off).
MAX_SWEEPS = 30
#: Eigenvalues within this fraction of the largest |eigenvalue| of the largest one share its
#: principal space (a repeated largest eigenvalue has no single principal direction).
DEGENERATE = 1e-9
#: cos^2 of the principal cone's half angle: 45 degrees, the covering angle of FCC's six link
#: axes <110> (every direction lies within 45 degrees of one, <100> at exactly 45 degrees of
#: four; theory §11.7).
CONE_COS2 = 0.5


@njit(cache=True)
def sym_eig3(s00, s11, s22, s01, s12, s02, w, v):
    """Eigen-decomposition of the symmetric tensor [[s00, s01, s02], [s01, s11, s12],
    [s02, s12, s22]]: eigenvalues into ``w`` (3,) in ascending order, unit eigenvectors into the
    columns of ``v`` (3, 3), orthonormal. Cyclic Jacobi rotations (Golub & Van Loan §8.5) until
    the off-diagonal part is below 1e-15 of the norm (or zero)."""
    a00, a11, a22, a01, a12, a02 = s00, s11, s22, s01, s12, s02
    for p in range(3):
        for q in range(3):
            v[p, q] = 1.0 if p == q else 0.0
    norm = a00 * a00 + a11 * a11 + a22 * a22 + 2.0 * (a01 * a01 + a12 * a12 + a02 * a02)
    for _ in range(MAX_SWEEPS):
        off = a01 * a01 + a12 * a12 + a02 * a02
        if off <= 1e-30 * norm:
            break
        for r in range(3):  # the pairs (0, 1), (0, 2), (1, 2)
            if r == 0:
                p, q, apq, app, aqq = 0, 1, a01, a00, a11
            elif r == 1:
                p, q, apq, app, aqq = 0, 2, a02, a00, a22
            else:
                p, q, apq, app, aqq = 1, 2, a12, a11, a22
            if apq == 0.0:
                continue
            theta = (aqq - app) / (2.0 * apq)
            if abs(theta) > 1e150:
                t = 0.5 / theta
            else:
                t = (1.0 if theta >= 0.0 else -1.0) / (abs(theta) + math.sqrt(theta * theta
                                                                               + 1.0))
            c = 1.0 / math.sqrt(t * t + 1.0)
            s = t * c
            # A <- G^T A G with G the rotation in the (p, q) plane: a_pq -> 0
            app_new = app - t * apq
            aqq_new = aqq + t * apq
            if r == 0:
                a00, a11, a01 = app_new, aqq_new, 0.0
                x, y = a02, a12  # (p, k), (q, k) with k = 2
                a02 = c * x - s * y
                a12 = s * x + c * y
            elif r == 1:
                a00, a22, a02 = app_new, aqq_new, 0.0
                x, y = a01, a12  # (p, k), (q, k) with k = 1
                a01 = c * x - s * y
                a12 = s * x + c * y
            else:
                a11, a22, a12 = app_new, aqq_new, 0.0
                x, y = a01, a02  # (p, k), (q, k) with k = 0
                a01 = c * x - s * y
                a02 = s * x + c * y
            for k in range(3):
                vp = v[k, p]
                vq = v[k, q]
                v[k, p] = c * vp - s * vq
                v[k, q] = s * vp + c * vq
    # sort ascending (three elements: a small network of swaps, columns of v along)
    w[0] = a00
    w[1] = a11
    w[2] = a22
    for p, q in ((0, 1), (1, 2), (0, 1)):
        if w[q] < w[p]:
            tmp = w[p]
            w[p] = w[q]
            w[q] = tmp
            for k in range(3):
                tmp = v[k, p]
                v[k, p] = v[k, q]
                v[k, q] = tmp


@njit(inline="always")
def gershgorin_max(s00, s11, s22, s01, s12, s02):
    """An upper bound of the largest eigenvalue (Gershgorin discs) [Pa]."""
    return max(s00 + abs(s01) + abs(s02), s11 + abs(s01) + abs(s12),
               s22 + abs(s02) + abs(s12))


@njit(inline="always")
def gershgorin_min(s00, s11, s22, s01, s12, s02):
    """A lower bound of the smallest eigenvalue (Gershgorin discs) [Pa]."""
    return min(s00 - abs(s01) - abs(s02), s11 - abs(s01) - abs(s12),
               s22 - abs(s02) - abs(s12))


@njit(cache=True)  # once per chunk: compiled once, shared by both kernels
def _virial_chunk3(lo, hi, x, links, intact, link_f, sigma):
    """Add sym(f_l (x) d_l) of the intact links lo:hi into sigma of both ends."""
    for l in range(np.uint64(lo), np.uint64(hi)):  # unsigned: no wraparound test per access
        if intact[l] == 0:
            continue
        i = np.uint64(links[l, 0])
        j = np.uint64(links[l, 1])
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        dz = x[j, 2] - x[i, 2]
        fx = link_f[l, 0]
        fy = link_f[l, 1]
        fz = link_f[l, 2]
        s0 = fx * dx
        s1 = fy * dy
        s2 = fz * dz
        s3 = 0.5 * (fx * dy + fy * dx)
        s4 = 0.5 * (fy * dz + fz * dy)
        s5 = 0.5 * (fx * dz + fz * dx)
        for e in (i, j):
            sigma[e, 0] += s0
            sigma[e, 1] += s1
            sigma[e, 2] += s2
            sigma[e, 3] += s3
            sigma[e, 4] += s4
            sigma[e, 5] += s5


@njit(cache=True)  # once per chunk: compiled once, shared by both kernels
def _virial_finish3(lo, hi, volume, halved, T, use_T, sigma):
    """sigma of elements lo:hi from their link sums: 1 / (2 V_i), the surface cells' map and
    the cut faces' shear (:func:`virial_stress3`)."""
    for i in range(lo, hi):
        c = 0.5 / volume[i]
        for k in range(6):
            sigma[i, k] *= c
        if use_T[i]:  # a surface cell: its star's response mapped to the bulk's (virial3d)
            s0, s1, s2 = sigma[i, 0], sigma[i, 1], sigma[i, 2]
            s3, s4, s5 = sigma[i, 3], sigma[i, 4], sigma[i, 5]
            for k in range(6):
                sigma[i, k] = (T[i, k, 0] * s0 + T[i, k, 1] * s1 + T[i, k, 2] * s2
                               + T[i, k, 3] * s3 + T[i, k, 4] * s4 + T[i, k, 5] * s5)
        cut = halved[i]
        if cut:
            if cut & 3:  # x or y cut: no xy
                sigma[i, 3] = 0.0
            if cut & 6:  # y or z: no yz
                sigma[i, 4] = 0.0
            if cut & 5:  # x or z: no xz
                sigma[i, 5] = 0.0


@njit(cache=True)
def virial_stress3(x, links, intact, link_f, volume, halved, T, use_T, sigma, schedule):
    """Element stress of 3D link-force laws from the link forces (returns 0 breaks):
    sigma_i = sym(sum_l f_l (x) d_l) / (2 V_i), f_l the link's (weighted) force on its first
    element and d_l = x_j - x_i (both ends get the same term), written as (xx, yy, zz, xy, yz,
    xz). For an affine deformation of the lattice it is the lattice's continuum stress. A cell
    halved by planar faces (``halved``: bit a set for a cut normal to axis a) holds only part of
    its star; its stress is that of the mirror-completed star (the cell read as the part of a
    cell symmetric about its faces), which keeps the normal components and has no shear across
    a cut face (theory §11.7): on a free, frictionless or symmetry face that is the traction
    condition, and without it an edge or corner cell's partial star (e.g. the corner's three
    half-weighted links) shows a shear stress of the order of the axial one in uniaxial
    tension. ``schedule``: the links' packed race-free schedule (``schedule.pack_link_schedule``),
    run colour by colour here and on the threads in the parallel variant (the same bits)."""
    start, order, cptr = unpack_rows_schedule(schedule)
    sigma[:, :] = 0.0
    for col in range(cptr.shape[0] - 1):
        for q in range(cptr[col], cptr[col + 1]):
            c = order[q]
            _virial_chunk3(start[c], start[c + 1], x, links, intact, link_f, sigma)
    _virial_finish3(0, sigma.shape[0], volume, halved, T, use_T, sigma)
    return 0


@njit(parallel=True)
def virial_stress3_parallel(x, links, intact, link_f, volume, halved, T, use_T, sigma,
                            schedule):
    """:func:`virial_stress3` with the chunks of a colour and the elements on the threads (the
    same sigma bit for bit at any thread count)."""
    start, order, cptr = unpack_rows_schedule(schedule)
    n = sigma.shape[0]
    for c in prange(CHUNKS):  # (a slice assignment here cost 15 us per call)
        for i in range(c * n // CHUNKS, (c + 1) * n // CHUNKS):
            for k in range(sigma.shape[1]):
                sigma[i, k] = 0.0
    for col in range(cptr.shape[0] - 1):
        for q in prange(cptr[col], cptr[col + 1]):
            c = order[q]
            _virial_chunk3(start[c], start[c + 1], x, links, intact, link_f, sigma)
    for c in prange(CHUNKS):
        _virial_finish3(c * n // CHUNKS, (c + 1) * n // CHUNKS, volume, halved, T, use_T, sigma)
    return 0


@njit(cache=True)
def smallest_principal3(sigma, i, w, v):
    """Smallest principal stress of element i [Pa] (w, v: work arrays of :func:`sym_eig3`)."""
    sym_eig3(sigma[i, 0], sigma[i, 1], sigma[i, 2], sigma[i, 3], sigma[i, 4], sigma[i, 5], w, v)
    return w[0]


@njit(cache=True)
def link_tension3(sigma, i, j, dx, dy, dz, principal, w, v):
    """The tensile stress that loads link (i, j) [Pa], sigma_bar = ½(sigma_i + sigma_j). With
    ``principal``: its largest principal stress s1 when the link lies within 45 degrees of the
    principal space (the eigenvectors whose eigenvalue equals s1 to DEGENERATE: one direction,
    or a plane or every direction for a repeated s1), i.e. sum_k (n . v_k)^2 >= 1/2, else -inf;
    otherwise the normal stress n . sigma_bar . n."""
    s00 = 0.5 * (sigma[i, 0] + sigma[j, 0])
    s11 = 0.5 * (sigma[i, 1] + sigma[j, 1])
    s22 = 0.5 * (sigma[i, 2] + sigma[j, 2])
    s01 = 0.5 * (sigma[i, 3] + sigma[j, 3])
    s12 = 0.5 * (sigma[i, 4] + sigma[j, 4])
    s02 = 0.5 * (sigma[i, 5] + sigma[j, 5])
    d2 = dx * dx + dy * dy + dz * dz
    if not principal:
        return (s00 * dx * dx + s11 * dy * dy + s22 * dz * dz
                + 2.0 * (s01 * dx * dy + s12 * dy * dz + s02 * dx * dz)) / d2
    sym_eig3(s00, s11, s22, s01, s12, s02, w, v)
    s1 = w[2]
    tol = DEGENERATE * max(abs(w[0]), abs(w[2]))
    cos2 = 0.0
    for k in range(3):
        if w[k] >= s1 - tol:
            c = dx * v[0, k] + dy * v[1, k] + dz * v[2, k]
            cos2 += c * c
    if cos2 >= (CONE_COS2 - 1e-9) * d2:
        return s1
    return -math.inf


@njit(cache=True)  # once per chunk: compiled once, shared by both kernels
def _find_crushed3(lo, hi, sigma, free, sc, hit):
    """Write into hit[lo:] the elements of lo:hi (not free) whose smallest principal stress
    is below -sc [Pa]; returns how many."""
    w = np.empty(3)
    v = np.empty((3, 3))
    k = lo
    for i in range(lo, hi):
        if free[i]:
            continue
        if gershgorin_min(sigma[i, 0], sigma[i, 1], sigma[i, 2], sigma[i, 3], sigma[i, 4],
                          sigma[i, 5]) >= -sc:
            continue
        if smallest_principal3(sigma, i, w, v) < -sc:
            hit[k] = i
            k += 1
    return k - lo


@njit(cache=True)  # once per chunk: compiled once, shared by both kernels
def _find_opened3(lo, hi, x, X, links, intact, sigma, free, strength, params, hit):
    """Write into hit[lo:] the intact links of lo:hi that break in tension
    (:func:`element_stress_check3`); returns how many."""
    principal = params[2] > 0.0
    w = np.empty(3)
    v = np.empty((3, 3))
    k = lo
    for l in range(np.uint64(lo), np.uint64(hi)):  # unsigned: no wraparound test per access
        if intact[l] == 0:
            continue
        i = np.uint64(links[l, 0])
        j = np.uint64(links[l, 1])
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        dz = x[j, 2] - x[i, 2]
        d2 = dx * dx + dy * dy + dz * dz
        X0 = X[j, 0] - X[i, 0]
        X1 = X[j, 1] - X[i, 1]
        X2 = X[j, 2] - X[i, 2]
        L2 = X0 * X0 + X1 * X1 + X2 * X2
        if free[i] and free[j]:
            opens = math.sqrt(d2 / L2) - 1.0 > strength[l] * params[1]
        elif d2 < L2:
            opens = False
        else:
            ub = 0.5 * gershgorin_max(sigma[i, 0] + sigma[j, 0], sigma[i, 1] + sigma[j, 1],
                                      sigma[i, 2] + sigma[j, 2], sigma[i, 3] + sigma[j, 3],
                                      sigma[i, 4] + sigma[j, 4], sigma[i, 5] + sigma[j, 5])
            opens = ub > strength[l] and \
                link_tension3(sigma, i, j, dx, dy, dz, principal, w, v) > strength[l]
        if opens:
            hit[k] = l
            k += 1
    return k - lo


@njit(cache=True)
def element_stress_check3(t, x, X, links, intact, break_time, break_mode, sigma, free, eptr,
                          elid, strength, params):
    """The 3D counterpart of :func:`kernels.element_stress_check` (same rules, same params:
    sigma_c [Pa], 1/E [1/Pa], principal flag). Compression first: an element whose smallest
    principal stress is below -sigma_c loses all its links (mode 2). Tension: a link breaks
    (mode 1) when :func:`link_tension3` exceeds ``strength[l]`` [Pa]; a link shorter than its
    rest length is not opened by tension; a link between two free elements breaks when its
    stretch exceeds strength[l] / E. The Gershgorin bounds skip the eigen-solve where the
    stress is far from the limit (exact: the bound holds for every eigenvalue). Found in fixed
    chunks, broken in increasing order, as :func:`kernels.element_stress_check`."""
    n = sigma.shape[0]
    m = links.shape[0]
    count = np.zeros(CHUNKS, dtype=np.int64)
    hit = np.empty(n, dtype=np.int64)
    for c in range(CHUNKS):
        count[c] = _find_crushed3(c * n // CHUNKS, (c + 1) * n // CHUNKS, sigma, free,
                                  params[0], hit)
    nb = _break_found(t, COMPRESSION, hit, count, n, eptr, elid, intact, break_time, break_mode)
    hit = np.empty(m, dtype=np.int64)
    for c in range(CHUNKS):
        count[c] = _find_opened3(c * m // CHUNKS, (c + 1) * m // CHUNKS, x, X, links, intact,
                                 sigma, free, strength, params, hit)
    return nb + _break_found(t, TENSION, hit, count, m, eptr, elid, intact, break_time,
                             break_mode)


@njit(parallel=True)
def element_stress_check3_parallel(t, x, X, links, intact, break_time, break_mode, sigma, free,
                                   eptr, elid, strength, params):
    """:func:`element_stress_check3` with the chunks of its two searches on the threads."""
    n = sigma.shape[0]
    m = links.shape[0]
    count = np.zeros(CHUNKS, dtype=np.int64)
    hit = np.empty(n, dtype=np.int64)
    for c in prange(CHUNKS):
        count[c] = _find_crushed3(c * n // CHUNKS, (c + 1) * n // CHUNKS, sigma, free,
                                  params[0], hit)
    nb = _break_found(t, COMPRESSION, hit, count, n, eptr, elid, intact, break_time, break_mode)
    hit = np.empty(m, dtype=np.int64)
    for c in prange(CHUNKS):
        count[c] = _find_opened3(c * m // CHUNKS, (c + 1) * m // CHUNKS, x, X, links, intact,
                                 sigma, free, strength, params, hit)
    return nb + _break_found(t, TENSION, hit, count, m, eptr, elid, intact, break_time,
                             break_mode)
