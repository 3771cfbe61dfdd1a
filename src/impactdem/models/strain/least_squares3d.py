"""Strain recovery ``least-squares-3d``: the linear least-squares fit of the link neighbours in
3D (docs/theory.md §11.5).

At element i, grad u = sum_j (u_j - u_i) (x) g_ij with g_ij = M_i^-1 D_ij, M_i = sum_j D_ij D_ij^T
over the intact-link neighbours (D_ij = X_j - X_i): exact for any affine field; F = I + grad u,
(n, 3, 3). Elements whose neighbours do not span 3D (fewer than 3, coplanar, or cond(M) above
``COND_LIMIT``) get zero weights and ``strain.flag`` = 2 (no strain: F = I). Uniform weights.
Integration consistency (B_j = sum_k V_k d(grad u_k)/du_j = 0, so a uniform stress leaves no
force at j): the plain fit has it at every element with 12 links next to a single plane face,
but not next to an edge of a box (measured: forces of 3 % of the surface forces under a uniform
strain there); ``integration = "auto"`` then applies the least-norm correction of
:func:`consistent_gradients3` at every element with a full star.

Symmetry planes: the elements of the face of a ``symmetry-plane`` condition get mirror ghosts,
the images of their real neighbours in the plane (displacement reflected), so their fit is the
full star of the whole body's element: with the half cells (lattices/fcc.py) the model is then
the exact mirror half of the whole body for F-based formulations too.
"""

from __future__ import annotations

import attrs
import numpy as np
from numba import njit, prange

from ...errors import ModelError
from ...interfaces import Kernel, Model, Setup, SetupContext
from ...params import param
from .operator import FLAG_NONE, exact_rows, least_norm, neighbour_csr_links

COND_LIMIT = 1e8
#: Interior consistency residual (fraction of V/R) above which ``auto`` corrects the operator.
AUTO_CONSISTENCY = 1e-9


def _with_mirror_ghosts(X, ptr, idx, mirror):
    """CSR rows with mirror ghosts appended: for an element on symmetry planes (bit a of
    ``mirror[i]`` set: the plane normal to axis a through X_i), every image S_A X_j of a real
    neighbour j under the reflections A of those planes (A non-empty, D_a != 0 for a in A, so
    the images are distinct). Returns (ptr, idx, d, sign) with d the (ghost) offsets and sign
    (nnz, 3) the reflection of each entry (u of the image is sign * u_j), and source (nnz,):
    the entry of the real neighbour an entry is the image of (itself for a real one)."""
    n = X.shape[0]
    rows_idx, rows_d, rows_s, rows_src = [], [], [], []
    counts = np.zeros(n, dtype=np.int64)
    start = 0
    tol = 1e-9 * float(np.median(np.linalg.norm(X[idx[:64]] - X[np.repeat(
        np.arange(n), np.diff(ptr))[:64]], axis=1))) if idx.size else 0.0
    for i in range(n):
        j = idx[ptr[i]:ptr[i + 1]]
        d = X[j] - X[i]
        planes = [a for a in range(3) if mirror[i] >> a & 1]
        out_j, out_d, out_s = [j], [d], [np.ones((j.size, 3))]
        out_src = [start + np.arange(j.size)]
        for r in range(1, 1 << len(planes)):
            A = [planes[b] for b in range(len(planes)) if r >> b & 1]
            keep = np.all(np.abs(d[:, A]) > tol, axis=1)
            sgn = np.ones(3)
            sgn[A] = -1.0
            out_j.append(j[keep])
            out_d.append(d[keep] * sgn)
            out_s.append(np.tile(sgn, (int(keep.sum()), 1)))
            out_src.append(start + np.flatnonzero(keep))
        rows_idx.append(np.concatenate(out_j))
        rows_d.append(np.concatenate(out_d))
        rows_s.append(np.concatenate(out_s))
        rows_src.append(np.concatenate(out_src))
        counts[i] = rows_idx[-1].size
        start += counts[i]
    new_ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=new_ptr[1:])
    return (new_ptr, np.concatenate(rows_idx).astype(np.int64), np.concatenate(rows_d),
            np.concatenate(rows_s), np.concatenate(rows_src).astype(np.int64))


def least_squares_operator3(X: np.ndarray, links: np.ndarray, *, intact=None,
                            cond_limit: float = COND_LIMIT, mirror=None,
                            return_source: bool = False):
    """(ptr, idx, grad, flag, sign): CSR neighbours, (nnz, 3) gradient weights, the per-element
    flag (2: no fit) and the (nnz, 3) reflection of each entry, over the intact links; with
    ``mirror`` (n,) bit masks, elements on symmetry planes get their mirror ghosts."""
    n = X.shape[0]
    ptr, idx, _ = neighbour_csr_links(n, links, intact)
    if mirror is not None and np.any(mirror):
        ptr, idx, d, sign, source = _with_mirror_ghosts(X, ptr, idx, np.asarray(mirror))
    else:
        d = X[idx] - X[np.repeat(np.arange(n), np.diff(ptr))]
        sign = np.ones((idx.size, 3))
        source = np.arange(idx.size)
    owner = np.repeat(np.arange(n), np.diff(ptr))
    M = np.zeros((n, 3, 3))
    np.add.at(M, owner, d[:, :, None] * d[:, None, :])
    w = np.linalg.eigvalsh(M)
    bad = (np.diff(ptr) < 3) | ~(w[:, 0] > w[:, 2] / cond_limit)
    Minv = np.zeros_like(M)
    Minv[~bad] = np.linalg.inv(M[~bad])
    grad = np.einsum("kab,kb->ka", Minv[owner], d)
    flag = np.where(bad, FLAG_NONE, 0).astype(np.int8)
    if return_source:
        return ptr, idx, grad, flag, sign, source
    return ptr, idx, grad, flag, sign


def entry_offsets(X, ptr, idx, sign) -> np.ndarray:
    """(nnz, 3) offsets of the (ghost) neighbours: sign * X_j - X_i for an entry of row i
    (the image of X_j in the planes through X_i)."""
    owner = np.repeat(np.arange(X.shape[0]), np.diff(ptr))
    Xi = X[owner]
    return sign * (X[idx] - Xi)


def consistency_residual3(ptr, idx, grad, volume, sign=None) -> np.ndarray:
    """B_j = sum_k V_k d(grad u_k)/du_j (n, 3): zero at every element whose shape function
    reaches no free surface (the divergence theorem; docs/theory.md §11.5). A ghost entry acts
    on its real source j with its reflection ``sign``."""
    n = volume.size
    owner = np.repeat(np.arange(n), np.diff(ptr))
    s = np.ones_like(grad) if sign is None else sign
    B = np.zeros((n, grad.shape[1]))
    np.add.at(B, idx, volume[owner, None] * s * grad)
    np.add.at(B, owner, -volume[owner, None] * grad)
    return B


def consistent_gradients3(ptr, idx, grad, flag, X, volume, interior, sign=None, *,
                          source=None, multiplicity=None, mirror=None, rows=None,
                          tol: float = 1e-12):
    """The least-norm correction of the weights that makes the operator integration
    consistent (B_j = 0) at the ``interior`` elements while every fitted row stays exact for
    affine fields (sum_k g_k (x) d_k = I): the 3D form of operator.consistent_gradients
    (variationally consistent nodal integration, Chen, Hillman & Ruter 2013), by a sparse direct
    solve of the normal equations.

    A model cut by symmetry planes corrects as the whole body would: a mirror-ghost entry is
    tied to its real ``source`` entry (dg_ghost = sign * dg_source, the whole body's symmetric
    correction), and the norm weighs every row by ``multiplicity`` (n,), its number of copies in
    the whole body relative to an interior row (1/2 per plane the element lies on), and every
    source by the number of entries tied to it. On a symmetry plane (bit a of ``mirror``) the
    normal component B_j[a] is not constrained: in the whole body it vanishes by symmetry (the
    rows on the far side of the plane, absent here, cancel it). ``rows`` (n,) bool: only these
    rows change (the band around the inconsistent elements; None: all)."""
    from scipy.sparse import coo_matrix

    n, dim = X.shape
    nnz = idx.size
    owner = np.repeat(np.arange(n), np.diff(ptr))
    sign = np.ones((nnz, dim)) if sign is None else sign
    source = np.arange(nnz) if source is None else np.asarray(source)
    offsets = entry_offsets(X, ptr, idx, sign)
    L = float(np.median(np.linalg.norm(offsets, axis=1))) if nnz else 1.0
    vol = volume / float(np.mean(volume))
    d = offsets / L
    m = np.ones(n) if multiplicity is None else np.asarray(multiplicity, dtype=float)
    weight = np.bincount(source, weights=m[owner], minlength=nnz)  # per source entry
    changes = np.ones(n, dtype=bool) if rows is None else np.asarray(rows, dtype=bool)
    real = np.flatnonzero((source == np.arange(nnz)) & changes[owner])
    unknown = np.full(nnz, -1, dtype=np.int64)
    unknown[real] = np.arange(real.size)
    col_of = unknown[source]  # the unknown an entry is tied to (-1: a fixed row)
    scale_of = 1.0 / np.sqrt(weight[real])  # dg_source = D y, min |y|^2 = weighted norm
    rows, cols, vals = [], [], []
    k = np.flatnonzero((flag[owner] < FLAG_NONE) & changes[owner])
    for a in range(dim):  # exactness: sum_k dg_k[b] d_k[a] = 0 (dim^2 rows per fitted row)
        for b in range(dim):
            rows.append(dim * dim * owner[k] + dim * a + b)
            cols.append(dim * col_of[k] + b)
            vals.append(d[k, a] * sign[k, b] * scale_of[col_of[k]])
    pos = np.full(n, -1, dtype=np.int64)
    pos[interior] = np.arange(interior.size)
    base = dim * dim * n
    free = np.ones((n, dim), dtype=bool)  # components of B_j constrained
    if mirror is not None:
        for a in range(dim):
            free[:, a] = (np.asarray(mirror) >> a & 1) == 0
    for comp in range(dim):  # consistency: B_j = 0 at the interior elements
        hit = np.flatnonzero((pos[idx] >= 0) & free[idx, comp] & changes[owner])  # to B_idx
        rows.append(base + dim * pos[idx[hit]] + comp)
        cols.append(dim * col_of[hit] + comp)
        vals.append(vol[owner[hit]] * scale_of[col_of[hit]])
        hit = np.flatnonzero((pos[owner] >= 0) & free[owner, comp] & changes[owner])
        rows.append(base + dim * pos[owner[hit]] + comp)
        cols.append(dim * col_of[hit] + comp)
        vals.append(-vol[owner[hit]] * sign[hit, comp] * scale_of[col_of[hit]])
    A = coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                   shape=(base + dim * interior.size, dim * real.size)).tocsr()
    rhs = np.zeros(A.shape[0])
    R = consistency_residual3(ptr, idx, grad, volume, sign)
    rhs[base:] = -(R * free)[interior].ravel() * L / float(np.mean(volume))
    rscale = float(np.abs(rhs).max()) if rhs.size else 0.0
    if rscale == 0.0:
        return grad
    sol = least_norm(A, rhs / rscale, tol)
    dg_real = sol.reshape(real.size, dim) * scale_of[:, None]
    out = grad.copy()
    moved = col_of >= 0
    out[moved] += sign[moved] * dg_real[col_of[moved]] * rscale / L
    return exact_rows(out, owner, d * L, (flag < FLAG_NONE) & changes)


@njit(cache=True)
def apply_gradient3(x, X, F, ptr, idx, grad, sign):
    """F_i = I + sum_k (s_k u_j - u_i) (x) g_k over the CSR row of i (3D; s_k the reflection
    of a mirror ghost, 1 for a real neighbour). Returns 0 (no energy). Unsigned stencil
    indices: no negative-index wraparound per access (docs/performance.md, "Unsigned
    indices")."""
    for i in range(x.shape[0]):
        _gradient_row3(i, x, X, F, ptr, idx, grad, sign)
    return 0.0


# Not cached on its own: compiled into the parallel step module (engine/codegen.py).
@njit(parallel=True)
def apply_gradient3_parallel(x, X, F, ptr, idx, grad, sign):
    """:func:`apply_gradient3` on the threads (each element writes its own F: bit-identical)."""
    for i in prange(x.shape[0]):
        _gradient_row3(i, x, X, F, ptr, idx, grad, sign)
    return 0.0


@njit(inline="always")
def _gradient_row3(i, x, X, F, ptr, idx, grad, sign):
    for a in range(3):
        for b in range(3):
            F[i, a, b] = 1.0 if a == b else 0.0
    for k in range(np.uint64(ptr[i]), np.uint64(ptr[i + 1])):
        j = np.uint64(idx[k])
        for a in range(3):
            du = sign[k, a] * (x[j, a] - X[j, a]) - (x[i, a] - X[i, a])
            for b in range(3):
                F[i, a, b] += du * grad[k, b]


@attrs.frozen
class LeastSquares3D(Model):
    """Linear least-squares fit of the link neighbours in 3D (exact for affine fields)."""

    kind = "strain_recovery"
    name = "least-squares-3d"
    consistency_order = 1

    integration: str = param("auto", doc="auto: correct the weights (least norm) where the plain "
                             "fit is not integration consistent at elements with all 12 links "
                             "(edges and corners of a box, cracks); nodal: the plain fit",
                             choices=("auto", "nodal"))

    def validate(self, scene) -> None:
        if getattr(scene.shape, "space", "") != "3d":
            raise ModelError("strain_recovery.model", "least-squares-3d fits 3D lattices; use "
                             "'least-squares' in plane strain and axisymmetry", value=self.name)

    def operator(self, lattice, intact=None, mirror=None):
        """(ptr, idx, grad, flag, sign) over the intact links (mirror ghosts on symmetry
        planes), integration-corrected as asked."""
        X, links = lattice.positions, lattice.links
        ptr, idx, grad, flag, sign, source = least_squares_operator3(
            X, links, intact=intact, mirror=mirror, return_source=True)
        if self.integration == "nodal" or idx.size == 0:
            return ptr, idx, grad, flag, sign
        interior = np.flatnonzero(np.diff(ptr) >= 12)  # full stars (ghosts count)
        res = consistency_residual3(ptr, idx, grad, lattice.volume, sign)
        if mirror is not None:  # on a symmetry plane the normal component is not a residual
            for a in range(3):
                res[(np.asarray(mirror) >> a & 1) == 1, a] = 0.0
        scale = lattice.volume / lattice.section_radius
        bad = interior[np.abs(res[interior]).max(axis=1) / scale[interior] > AUTO_CONSISTENCY]
        if bad.size:
            # only the rows that touch an inconsistent element change (a band along edges);
            # the constraints are the interior elements those rows touch
            n = lattice.n_elements
            band = _grow(ptr, idx, bad, n)
            touched = _grow(ptr, idx, np.flatnonzero(band), n)
            interior = interior[touched[interior]]
            mult = None if mirror is None else \
                2.0 ** -np.array([bin(int(b)).count("1") for b in mirror])
            grad = consistent_gradients3(ptr, idx, grad, flag, X, lattice.volume, interior,
                                         sign, source=source, multiplicity=mult,
                                         mirror=mirror, rows=band)
        return ptr, idx, grad, flag, sign

    def _shared(self, ptr, idx, grad, flag, sign) -> dict:
        return {"strain.ptr": ptr, "strain.idx": idx, "strain.grad": grad,
                "strain.sign": np.ones(idx.size), "strain.sign3": sign, "strain.flag": flag}

    def rebuild(self, lattice, arrays, intact, broken_links) -> dict:
        """The operator over the intact links after links broke (full vectorised rebuild,
        the same mirror planes)."""
        return self._shared(*self.operator(lattice, intact,
                                           arrays.get("strain_recovery.mirror")))

    def setup(self, ctx: SetupContext) -> Setup:
        lat = ctx.lattice
        mirror = symmetry_mask(ctx)
        shared = self._shared(*self.operator(lat, mirror=mirror))
        shared["F"] = np.tile(np.eye(3), (lat.n_elements, 1, 1))
        kernel = Kernel("strain", apply_gradient3,
                        ("x", "X", "F", "strain.ptr", "strain.idx", "strain.grad",
                         "strain.sign3"))
        ghosts = int(shared["strain.idx"].size - 2 * lat.n_links)
        return Setup(shared=shared, arrays={"mirror": mirror}, kernels=[kernel], state=(),
                     derived={"flagged elements": int(np.count_nonzero(shared["strain.flag"])),
                              "mirror ghost entries": ghosts})


def _grow(ptr, idx, elements, n) -> np.ndarray:
    """(n,) bool: ``elements`` and their operator neighbours."""
    out = np.zeros(n, dtype=bool)
    out[elements] = True
    owner = np.repeat(np.arange(n), np.diff(ptr))
    out[idx[np.isin(owner, elements)]] = True
    return out


def symmetry_mask(ctx: SetupContext) -> np.ndarray:
    """(n,) int64 bit masks: bit a set for the elements of the face of a ``symmetry-plane``
    condition normal to axis a (their fits get mirror ghosts)."""
    from ..boundaries3d import AXES

    mask = np.zeros(ctx.lattice.n_elements, dtype=np.int64)
    for bc in ctx.scene.boundary:
        if getattr(bc, "name", "") != "symmetry-plane":
            continue
        face = bc.face or f"symmetry-{bc.axis}"
        elements = ctx.lattice.faces.get(face)
        if elements is not None:
            mask[elements] |= 1 << AXES.index(bc.axis)
    return mask


def _no_2d_kit(cls):
    """The strain kit runs on 2D lattices; least-squares-3d is checked in
    tests/test_3d_stress.py."""
    return []


LeastSquares3D.conformance_examples = classmethod(_no_2d_kit)
MODELS = (LeastSquares3D,)
