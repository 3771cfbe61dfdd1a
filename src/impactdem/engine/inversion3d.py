"""The 3D lattice-inversion health check: signed volumes of the lattice's tetrahedra.

The tetrahedra are the 4-cliques of the link graph (four mutually linked elements). In the FCC
lattice (models/lattices/fcc.py, nearest-neighbour links of length sqrt(2) h) these are exactly
its tetrahedral holes, regular with edge sqrt(2) h and volume h^3/3, two per site; the other
holes (octahedra, whose opposite corners are 2 h apart and not linked) have no 4-clique. An
element is *inverted* when a tetrahedron of intact links has changed the sign of its volume
6 V = (x_b - x_a) . ((x_c - x_a) x (x_d - x_a)) against the reference configuration: the
material has passed through itself (the 3D version of the 2D triangle check,
engine/simulation.py ``HealthMonitor.check_inversion``).

Why tetrahedra and not det F <= 0 of the recovered deformation gradient: the least-squares F
of an element is a fit over its 12 neighbours; with a centred star (sum of X_ij = 0) a rigid
shift of the element alone does not enter it, so an element pushed straight through its
neighbour shell keeps det F = 1 (tests/test_3d_inversion.py shows it), and elements without a
fit (strain.flag >= 2) and link-force laws without a strain recovery have no F at all. The
tetrahedra see the element's own position, need no strain recovery, and cost one triple product
each (n_tet ~ 2 n). :func:`inverted_elements` (det F <= 0 where a fit exists) is kept as a
second, cheaper signal.

What it can miss: interpenetration of parts that are not linked (two bodies, the faces of a
crack, a fold of the surface onto itself): no tetrahedron spans them, as in 2D (a contact law
keeps them apart); an element that has moved into an octahedral hole (the octahedra, 2/3 of
the volume, have no 4-clique: moved 1.5 h along [100] an element has passed its four neighbours
at x = h and no tetrahedron has flipped; it flips them on the way out, tests/test_3d_inversion.py);
and tetrahedra with a broken link, which are not checked once any of their six links has
failed.
"""

from __future__ import annotations

import attrs
import numpy as np
from numba import njit

from ..models.strain.operator import neighbour_csr_links


@njit(cache=True)
def _link_id(ptr, idx, lid, i, j):
    """The link number between i and j (binary search of i's sorted neighbours), -1 if none."""
    lo = ptr[i]
    hi = ptr[i + 1]
    while lo < hi:
        mid = (lo + hi) // 2
        if idx[mid] < j:
            lo = mid + 1
        else:
            hi = mid
    if lo < ptr[i + 1] and idx[lo] == j:
        return lid[lo]
    return -1


@njit(cache=True)
def _cliques(ptr, idx, lid, tets, tet_links, fill):
    """Count (fill False) or write the 4-cliques i < j < k < l and their six link numbers
    (ij, ik, il, jk, jl, kl)."""
    t = 0
    n = ptr.shape[0] - 1
    for i in range(n):
        for a in range(ptr[i], ptr[i + 1]):
            j = idx[a]
            if j <= i:
                continue
            for b in range(a + 1, ptr[i + 1]):
                k = idx[b]
                ljk = _link_id(ptr, idx, lid, j, k)
                if ljk < 0:
                    continue
                for c in range(b + 1, ptr[i + 1]):
                    m = idx[c]
                    ljm = _link_id(ptr, idx, lid, j, m)
                    if ljm < 0:
                        continue
                    lkm = _link_id(ptr, idx, lid, k, m)
                    if lkm < 0:
                        continue
                    if fill:
                        tets[t, 0] = i
                        tets[t, 1] = j
                        tets[t, 2] = k
                        tets[t, 3] = m
                        tet_links[t, 0] = lid[a]
                        tet_links[t, 1] = lid[b]
                        tet_links[t, 2] = lid[c]
                        tet_links[t, 3] = ljk
                        tet_links[t, 4] = ljm
                        tet_links[t, 5] = lkm
                    t += 1
    return t


def lattice_tetrahedra(n: int, links: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((t, 4) int64 elements i < j < k < l, (t, 6) int64 their links ij, ik, il, jk, jl, kl):
    every four mutually linked elements."""
    ptr, idx, lid = neighbour_csr_links(n, links)
    none = np.zeros((0, 4), np.int64)
    count = _cliques(ptr, idx, lid, none, np.zeros((0, 6), np.int64), False)
    tets = np.empty((count, 4), np.int64)
    tet_links = np.empty((count, 6), np.int64)
    _cliques(ptr, idx, lid, tets, tet_links, True)
    return tets, tet_links


@njit(cache=True)
def _volume6(x, tets, t):
    """6 V_t = (x_b - x_a) . ((x_c - x_a) x (x_d - x_a)) [m^3] of tetrahedron t."""
    a, b, c, d = tets[t, 0], tets[t, 1], tets[t, 2], tets[t, 3]
    u0 = x[b, 0] - x[a, 0]
    u1 = x[b, 1] - x[a, 1]
    u2 = x[b, 2] - x[a, 2]
    v0 = x[c, 0] - x[a, 0]
    v1 = x[c, 1] - x[a, 1]
    v2 = x[c, 2] - x[a, 2]
    w0 = x[d, 0] - x[a, 0]
    w1 = x[d, 1] - x[a, 1]
    w2 = x[d, 2] - x[a, 2]
    return u0 * (v1 * w2 - v2 * w1) + u1 * (v2 * w0 - v0 * w2) + u2 * (v0 * w1 - v1 * w0)


@njit(cache=True)
def signed_volumes6(x, tets, out):
    """out[t] = 6 V_t (:func:`_volume6`) of every tetrahedron [m^3]."""
    for t in range(tets.shape[0]):
        out[t] = _volume6(x, tets, t)


@njit(cache=True)
def inverted_tetrahedra(x, tets, ref_sign, tet_links, intact, check_intact, flipped):
    """flipped[t] = the tetrahedron's volume has left the sign of the reference (<= 0 after the
    sign), among those whose six links are intact (``check_intact``; otherwise all); returns
    the count and the first flipped tetrahedron (-1 if none)."""
    count = 0
    first = -1
    for t in range(tets.shape[0]):
        flipped[t] = False
        if check_intact:
            ok = True
            for e in range(6):
                if not intact[tet_links[t, e]]:
                    ok = False
                    break
            if not ok:
                continue
        if _volume6(x, tets, t) * ref_sign[t] <= 0.0:
            flipped[t] = True
            if first < 0:
                first = t
            count += 1
    return count, first


@njit(cache=True)
def inverted_elements(F, flag):
    """Number of elements with a strain fit (flag < 2) whose recovered F has det F <= 0."""
    count = 0
    for i in range(F.shape[0]):
        if flag[i] >= 2:
            continue
        f = F[i]
        det = (f[0, 0] * (f[1, 1] * f[2, 2] - f[1, 2] * f[2, 1])
               - f[0, 1] * (f[1, 0] * f[2, 2] - f[1, 2] * f[2, 0])
               + f[0, 2] * (f[1, 0] * f[2, 1] - f[1, 1] * f[2, 0]))
        if det <= 0.0:
            count += 1
    return count


@attrs.define
class TetrahedronCheck:
    """The tetrahedra of a 3D lattice and their reference orientation; :meth:`count` is the
    per-frame check (engine/simulation.py ``HealthMonitor``)."""

    tets: np.ndarray
    tet_links: np.ndarray
    ref_sign: np.ndarray
    flipped: np.ndarray

    @classmethod
    def build(cls, X: np.ndarray, links: np.ndarray) -> TetrahedronCheck:
        tets, tet_links = lattice_tetrahedra(X.shape[0], links)
        v6 = np.empty(tets.shape[0])
        signed_volumes6(X, tets, v6)
        return cls(tets, tet_links, np.sign(v6), np.zeros(tets.shape[0], np.bool_))

    @property
    def size(self) -> int:
        return int(self.tets.shape[0])

    def count(self, x: np.ndarray, intact: np.ndarray | None = None) -> tuple[int, int]:
        """(number of inverted tetrahedra of intact links, an element of the first one or
        -1)."""
        check = intact is not None
        mask = intact if check else np.ones(1, np.bool_)
        n, first = inverted_tetrahedra(x, self.tets, self.ref_sign, self.tet_links, mask, check,
                                       self.flipped)
        return int(n), (int(self.tets[first, 0]) if first >= 0 else -1)
