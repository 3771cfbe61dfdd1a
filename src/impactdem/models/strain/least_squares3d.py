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
:func:`consistent_gradients3` at every element with all 12 links.
"""

from __future__ import annotations

import attrs
import numpy as np
from numba import njit

from ...errors import ModelError
from ...interfaces import Kernel, Model, Setup, SetupContext
from ...params import param
from .operator import FLAG_NONE, neighbour_csr_links

COND_LIMIT = 1e8
#: Interior consistency residual (fraction of V/R) above which ``auto`` corrects the operator.
AUTO_CONSISTENCY = 1e-9


def least_squares_operator3(X: np.ndarray, links: np.ndarray, *, intact=None,
                            cond_limit: float = COND_LIMIT):
    """(ptr, idx, grad, flag): CSR neighbours, (nnz, 3) gradient weights and the per-element
    flag (2: no fit) over the intact links."""
    n = X.shape[0]
    ptr, idx, _ = neighbour_csr_links(n, links, intact)
    owner = np.repeat(np.arange(n), np.diff(ptr))
    d = X[idx] - X[owner]
    M = np.zeros((n, 3, 3))
    np.add.at(M, owner, d[:, :, None] * d[:, None, :])
    w = np.linalg.eigvalsh(M)
    bad = (np.diff(ptr) < 3) | ~(w[:, 0] > w[:, 2] / cond_limit)
    Minv = np.zeros_like(M)
    Minv[~bad] = np.linalg.inv(M[~bad])
    grad = np.einsum("kab,kb->ka", Minv[owner], d)
    flag = np.where(bad, FLAG_NONE, 0).astype(np.int8)
    return ptr, idx, grad, flag


def consistency_residual3(ptr, idx, grad, volume) -> np.ndarray:
    """B_j = sum_k V_k d(grad u_k)/du_j (n, 3): zero at every element whose shape function
    reaches no free surface (the divergence theorem; docs/theory.md §11.5)."""
    n = volume.size
    owner = np.repeat(np.arange(n), np.diff(ptr))
    B = np.zeros((n, grad.shape[1]))
    np.add.at(B, idx, volume[owner, None] * grad)
    np.add.at(B, owner, -volume[owner, None] * grad)
    return B


def consistent_gradients3(ptr, idx, grad, flag, X, volume, interior, *, tol: float = 1e-12):
    """The least-norm correction of the weights that makes the operator integration
    consistent (B_j = 0) at the ``interior`` elements while every fitted row stays exact for
    affine fields (sum_k g_k (x) d_k = I): the 3D form of operator.consistent_gradients
    (variationally consistent nodal integration, Chen, Hillman & Ruter 2013), by a sparse direct
    solve of the normal equations."""
    from scipy.sparse import coo_matrix, identity
    from scipy.sparse.linalg import splu

    n, dim = X.shape
    nnz = idx.size
    owner = np.repeat(np.arange(n), np.diff(ptr))
    L = float(np.median(np.linalg.norm(X[idx] - X[owner], axis=1))) if nnz else 1.0
    vol = volume / float(np.mean(volume))
    d = (X[idx] - X[owner]) / L
    rows, cols, vals = [], [], []
    k = np.flatnonzero(flag[owner] < FLAG_NONE)
    for a in range(dim):  # exactness: sum_k dg_k[b] d_k[a] = 0 (dim^2 rows per fitted row)
        for b in range(dim):
            rows.append(dim * dim * owner[k] + dim * a + b)
            cols.append(dim * k + b)
            vals.append(d[k, a])
    pos = np.full(n, -1, dtype=np.int64)
    pos[interior] = np.arange(interior.size)
    base = dim * dim * n
    for comp in range(dim):  # consistency: B_j = 0 at the interior elements
        hit = pos[idx] >= 0
        rows.append(base + dim * pos[idx[hit]] + comp)
        cols.append(dim * np.flatnonzero(hit) + comp)
        vals.append(vol[owner[hit]])
        hit = pos[owner] >= 0
        rows.append(base + dim * pos[owner[hit]] + comp)
        cols.append(dim * np.flatnonzero(hit) + comp)
        vals.append(-vol[owner[hit]])
    A = coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                   shape=(base + dim * interior.size, dim * nnz)).tocsr()
    rhs = np.zeros(A.shape[0])
    R = consistency_residual3(ptr, idx, grad, volume)
    rhs[base:] = -R[interior].ravel() * L / float(np.mean(volume))
    scale = float(np.abs(rhs).max()) if rhs.size else 0.0
    if scale == 0.0:
        return grad
    AAt = (A @ A.T).tocsc()
    eps = tol * float(AAt.diagonal().max())
    lu = splu(AAt + eps * identity(AAt.shape[0], format="csc"))
    b = rhs / scale
    sol = A.T @ lu.solve(b)
    for _ in range(2):  # iterative refinement against the regularisation
        sol += A.T @ lu.solve(b - A @ sol)
    out = grad + sol.reshape(nnz, dim) * scale / L
    M = np.zeros((n, dim, dim))  # exactness to round-off, row by row
    np.add.at(M, owner, out[:, :, None] * (d * L)[:, None, :])
    ok = flag < FLAG_NONE
    Minv = np.tile(np.eye(dim), (n, 1, 1))
    Minv[ok] = np.linalg.inv(M[ok])
    return np.einsum("kab,kb->ka", Minv[owner], out)


@njit(cache=True)
def apply_gradient3(x, X, F, ptr, idx, grad):
    """F_i = I + sum_k (u_j - u_i) (x) g_k over the CSR row of i (3D). Returns 0 (no energy)."""
    for i in range(x.shape[0]):
        for a in range(3):
            for b in range(3):
                F[i, a, b] = 1.0 if a == b else 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            for a in range(3):
                du = (x[j, a] - X[j, a]) - (x[i, a] - X[i, a])
                for b in range(3):
                    F[i, a, b] += du * grad[k, b]
    return 0.0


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

    def operator(self, lattice, intact=None):
        """(ptr, idx, grad, flag) over the intact links, integration-corrected as asked."""
        X, links = lattice.positions, lattice.links
        ptr, idx, grad, flag = least_squares_operator3(X, links, intact=intact)
        if self.integration == "nodal" or idx.size == 0:
            return ptr, idx, grad, flag
        kept = links if intact is None else links[np.asarray(intact, dtype=bool)]
        count = np.bincount(kept.ravel(), minlength=lattice.n_elements)
        interior = np.flatnonzero(count >= 12)
        res = consistency_residual3(ptr, idx, grad, lattice.volume)
        scale = lattice.volume / lattice.section_radius
        if interior.size and np.max(np.abs(res[interior]).max(axis=1) / scale[interior]) \
                > AUTO_CONSISTENCY:
            grad = consistent_gradients3(ptr, idx, grad, flag, X, lattice.volume, interior)
        return ptr, idx, grad, flag

    def rebuild(self, lattice, arrays, intact, broken_links) -> dict:
        """The operator over the intact links after links broke (full vectorised rebuild)."""
        ptr, idx, grad, flag = self.operator(lattice, intact)
        return {"strain.ptr": ptr, "strain.idx": idx, "strain.grad": grad,
                "strain.sign": np.ones(idx.size), "strain.flag": flag}

    def setup(self, ctx: SetupContext) -> Setup:
        lat = ctx.lattice
        ptr, idx, grad, flag = self.operator(lat)
        shared = {"strain.ptr": ptr, "strain.idx": idx, "strain.grad": grad,
                  "strain.sign": np.ones(idx.size), "strain.flag": flag,
                  "F": np.tile(np.eye(3), (lat.n_elements, 1, 1))}
        kernel = Kernel("strain", apply_gradient3,
                        ("x", "X", "F", "strain.ptr", "strain.idx", "strain.grad"))
        return Setup(shared=shared, kernels=[kernel], state=(),
                     derived={"flagged elements": int(np.count_nonzero(flag))})


def _no_2d_kit(cls):
    """The strain kit runs on 2D lattices; least-squares-3d is checked in
    tests/test_3d_stress.py."""
    return []


LeastSquares3D.conformance_examples = classmethod(_no_2d_kit)
MODELS = (LeastSquares3D,)
