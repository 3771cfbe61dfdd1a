"""Hoop energy of ring elements (docs/theory.md §3): shared by the link laws with links that
carry only the in-plane energy (``elastic``, ``paper``, ``mls-shear``).

Each element's term touches f[i] and T[i] only, so the loops run element-parallel as they are:
the ``_parallel`` forms (for the parallel step module) give the same f and T for any thread
count; their energy is summed per thread (equal to the serial sum to round-off)."""

from numba import njit, prange


@njit(inline="always")
def _hoop(i, x, X, f, volume, F, T, lam, mu):
    r0 = X[i, 0]
    eth = x[i, 0] / r0 - 1.0
    tr = F[i, 0, 0] + F[i, 1, 1] - 2.0
    V = volume[i]
    f[i, 0] -= V * ((lam + 2.0 * mu) * eth + lam * tr) / r0
    c = lam * V * eth
    T[i, 0, 0] += c
    T[i, 1, 1] += c
    return V * ((0.5 * lam + mu) * eth * eth + lam * eth * tr)


@njit
def add_hoop(x, X, f, volume, F, T, lam, mu):
    """Add V [(lambda/2 + mu) e_t^2 + lambda e_t tr2(e)] with e_t = r/r0 - 1, tr2 from F.

    The hoop force goes into f directly; the coupling's derivative with respect to F (lambda V e_t
    on the in-plane diagonal) into T, for the caller to scatter through the strain operator.
    Returns the energy [J].
    """
    e = 0.0
    for i in range(x.shape[0]):
        e += _hoop(i, x, X, f, volume, F, T, lam, mu)
    return e


@njit(parallel=True)
def add_hoop_parallel(x, X, f, volume, F, T, lam, mu):
    """:func:`add_hoop` on the threads."""
    e = 0.0
    for i in prange(x.shape[0]):
        e += _hoop(i, x, X, f, volume, F, T, lam, mu)
    return e


@njit(inline="always")
def _hoop_green_lagrange(i, x, X, f, volume, F, T, lam, mu, ep):
    r0 = X[i, 0]
    s = x[i, 0] / r0
    eth = 0.5 * (s * s - 1.0) - ep[i, 3]
    tr = 0.5 * (F[i, 0, 0] ** 2 + F[i, 1, 0] ** 2 + F[i, 0, 1] ** 2 + F[i, 1, 1] ** 2) - 1.0
    tr -= ep[i, 0] + ep[i, 1]
    V = volume[i]
    f[i, 0] -= V * ((lam + 2.0 * mu) * eth + lam * tr) * s / r0
    c = lam * V * eth
    for a in range(2):
        for b in range(2):
            T[i, a, b] += c * F[i, a, b]
    return V * ((0.5 * lam + mu) * eth * eth + lam * eth * tr)


@njit
def add_hoop_green_lagrange(x, X, f, volume, F, T, lam, mu, ep):
    """The same hoop energy in Green-Lagrange strains (objective at finite rotation):
    e_t = ½((r/r0)^2 - 1), tr2 = E_00 + E_11 with E = ½(F^T F - I), minus the plastic parts ep.

    d e_t / d r = r / r0^2 and d tr2 / dF = F (in-plane), so the coupling adds lambda V e_t F to T.
    """
    e = 0.0
    for i in range(x.shape[0]):
        e += _hoop_green_lagrange(i, x, X, f, volume, F, T, lam, mu, ep)
    return e


@njit(parallel=True)
def add_hoop_green_lagrange_parallel(x, X, f, volume, F, T, lam, mu, ep):
    """:func:`add_hoop_green_lagrange` on the threads."""
    e = 0.0
    for i in prange(x.shape[0]):
        e += _hoop_green_lagrange(i, x, X, f, volume, F, T, lam, mu, ep)
    return e
