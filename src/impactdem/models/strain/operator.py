"""Linear gradient operators in CSR form and the kernel that applies them (docs/theory.md §4).

For element i with entries k = ptr[i]..ptr[i+1]-1, neighbour j = idx[k], weight vector
g_k = grad[k] and mirror sign s_k = sign[k] (+1; -1 for a mirror ghost of j across the axis, whose
displacement is (-u_r,j, u_z,j)), with S_k = diag(s_k, 1):

    grad_X u (X_i) = sum_k (S_k u_j - u_i) (x) g_k,     F_i = I + grad_X u (X_i)

(total Lagrangian: the g_ij are computed once in the reference configuration). In axisymmetry the
third diagonal component is the ring's own hoop stretch F_tt = r_i / r0_i.

Every recovery (least squares, MLS with any basis, weight, derivative type or axis treatment) is
one such operator, so one kernel applies them all and its cost depends only on nnz per element.
Because the operator is linear, g_k = d(grad u_i)/d(S_k u_j) is also what an energy-consistent
formulation needs for the nodal forces f_j = -sum_i V_i P_i . grad phi_j(X_i) (the adjoint).

``strain.flag`` is an int8 level code: 0 = the requested fit, 1 = degraded fit (MLS quadratic fell
back to linear), 2 = no fit (too few visible neighbours or a singular/badly conditioned moment
matrix: zero weights, so the in-plane gradient is zero there). ``flag > 0`` means "fell back".

This module also holds the pieces shared by the recoveries: the intact-link adjacency, the
*visible* neighbour sets (intact-link neighbourhood within the support, with optional mirror
ghosts), the rows a set of broken links invalidates, row splicing, and Python helpers
(:func:`gradient`, :func:`recover`, :func:`gradient_operator`) for tests and post-processing.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

#: Neighbours closer than (1 - SUPPORT_EPS) * radius are inside the support. Nodes on the support
#: boundary have zero weight for every weight function offered; leaving them out keeps nnz (and
#: the kernel cost) minimal and the stencil independent of rounding at q = 1.
SUPPORT_EPS = 1e-9

#: Level codes of ``strain.flag``.
FLAG_OK, FLAG_DEGRADED, FLAG_NONE = 0, 1, 2


def neighbour_csr(n: int, links: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """CSR (ptr, idx) of the link neighbours of every element, sorted by neighbour index."""
    ptr, idx, _ = neighbour_csr_links(n, links)
    return ptr, idx


def neighbour_csr_links(n: int, links: np.ndarray, intact: np.ndarray | None = None):
    """(ptr, idx, link_id): CSR link neighbours sorted by neighbour index, with the link number.

    ``intact`` (n_links,) bool keeps only the intact links (None: all).
    """
    links = np.asarray(links, dtype=np.int64).reshape(-1, 2)
    lid = np.arange(links.shape[0], dtype=np.int64)
    if intact is not None:
        keep = np.asarray(intact, dtype=bool)
        links, lid = links[keep], lid[keep]
    both = np.concatenate([links, links[:, ::-1]])
    lid2 = np.concatenate([lid, lid])
    order = np.lexsort((both[:, 1], both[:, 0]))
    both, lid2 = both[order], lid2[order]
    counts = np.bincount(both[:, 0], minlength=n)
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=ptr[1:])
    return ptr, both[:, 1].astype(np.int64), lid2


@njit(cache=True)
def _stencil_pass(X, aptr, aidx, radius, mirror, rows, ptr, idx, sign, stamp, queue, fill):
    """BFS over intact links inside each row's support disk; count (fill=False) or fill entries."""
    for r in range(rows.size):
        i = rows[r]
        cut2 = (radius[i] * (1.0 - SUPPORT_EPS)) ** 2
        xi = X[i, 0]
        yi = X[i, 1]
        stamp[i] = r
        queue[0] = i
        head = 0
        tail = 1
        while head < tail:
            a = queue[head]
            head += 1
            for e in range(aptr[a], aptr[a + 1]):
                b = aidx[e]
                if stamp[b] != r:
                    dx = X[b, 0] - xi
                    dy = X[b, 1] - yi
                    if dx * dx + dy * dy < cut2:
                        stamp[b] = r
                        queue[tail] = b
                        tail += 1
        nreal = tail - 1
        ng = 0
        if mirror:
            for t in range(tail):
                b = queue[t]
                dx = X[b, 0] + xi
                dy = X[b, 1] - yi
                if dx * dx + dy * dy < cut2:
                    ng += 1
        if not fill:
            ptr[r + 1] = nreal + ng
            for t in range(tail):
                stamp[queue[t]] = -1
            continue
        k = ptr[r]
        real = np.sort(queue[1:tail])
        for t in range(nreal):
            idx[k] = real[t]
            sign[k] = 1.0
            k += 1
        if mirror:
            allv = np.sort(queue[0:tail])
            for t in range(tail):
                b = allv[t]
                dx = X[b, 0] + xi
                dy = X[b, 1] - yi
                if dx * dx + dy * dy < cut2:
                    idx[k] = b
                    sign[k] = -1.0
                    k += 1
        for t in range(tail):  # reset the stamps this row used
            stamp[queue[t]] = -1


def visible_neighbours(X: np.ndarray, links: np.ndarray, radius, *, intact=None,
                       mirror: bool = False, elements=None):
    """Visible neighbour sets: (ptr, idx, sign) CSR over ``elements`` (default: all, in order).

    The set of element i is every element reachable from i through intact links without leaving
    the support disk |X - X_i| < radius_i [m] (``radius`` scalar or (n,)), so a broken link (a
    crack) hides the elements on its far side. With ``mirror`` (axisymmetry) the mirror ghost
    (-r_j, z_j) of every visible element j (including i itself) that lies inside the disk is added
    with sign -1 (the axis is a symmetry line, not a crack). Rows are sorted: real neighbours by
    index, then ghosts by index. The failure issue calls this again with the new ``intact`` mask
    and ``elements = affected_elements(...)``, then :func:`splice_rows`.
    """
    X = np.ascontiguousarray(X, dtype=np.float64)
    n = X.shape[0]
    radius = np.broadcast_to(np.asarray(radius, dtype=np.float64), (n,)).copy()
    rows = np.arange(n, dtype=np.int64) if elements is None else np.asarray(elements, np.int64)
    aptr, aidx, _ = neighbour_csr_links(n, links, intact)
    stamp = np.full(n, -1, dtype=np.int64)
    queue = np.empty(n, dtype=np.int64)
    ptr = np.zeros(rows.size + 1, dtype=np.int64)
    dummy_i, dummy_s = np.empty(0, np.int64), np.empty(0)
    _stencil_pass(X, aptr, aidx, radius, mirror, rows, ptr, dummy_i, dummy_s, stamp, queue, False)
    np.cumsum(ptr[1:], out=ptr[1:])
    idx = np.empty(ptr[-1], dtype=np.int64)
    sign = np.empty(ptr[-1])
    _stencil_pass(X, aptr, aidx, radius, mirror, rows, ptr, idx, sign, stamp, queue, True)
    return ptr, idx, sign


def affected_elements(X: np.ndarray, radius, broken_links: np.ndarray) -> np.ndarray:
    """Elements whose visible set may change when ``broken_links`` (m, 2) break.

    A link can only matter to element i if both its ends lie in i's support disk (the BFS never
    leaves the disk), so only those rows need recomputing. Cost O(n m) (m small per step).
    """
    X = np.asarray(X, dtype=np.float64)
    n = X.shape[0]
    cut2 = (np.broadcast_to(np.asarray(radius, dtype=np.float64), (n,)) * (1 - SUPPORT_EPS)) ** 2
    hit = np.zeros(n, dtype=bool)
    for a, b in np.asarray(broken_links, dtype=np.int64).reshape(-1, 2):
        da = np.sum((X - X[a]) ** 2, axis=1)
        db = np.sum((X - X[b]) ** 2, axis=1)
        hit |= (da < cut2) & (db < cut2)
    return np.flatnonzero(hit)


def splice_rows(ptr, idx, grad, sign, rows, sub_ptr, sub_idx, sub_grad, sub_sign):
    """Replace the CSR rows ``rows`` by the sub-operator (sub_ptr over ``rows``); new arrays."""
    n = ptr.size - 1
    counts = np.diff(ptr).copy()
    counts[rows] = np.diff(sub_ptr)
    new_ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=new_ptr[1:])
    keep = np.ones(n, dtype=bool)
    keep[rows] = False
    old_owner = np.repeat(np.arange(n), np.diff(ptr))
    sel = keep[old_owner]
    new_owner = np.repeat(np.arange(n), counts)
    dst_keep = keep[new_owner]
    out_idx = np.empty(new_ptr[-1], dtype=np.int64)
    out_grad = np.empty((new_ptr[-1], 2))
    out_sign = np.empty(new_ptr[-1])
    out_idx[dst_keep], out_grad[dst_keep], out_sign[dst_keep] = idx[sel], grad[sel], sign[sel]
    # the replaced rows, in the order of the new layout (rows may be unsorted)
    order = np.argsort(rows, kind="stable")
    seg = np.concatenate([np.arange(sub_ptr[r], sub_ptr[r + 1]) for r in order] or
                         [np.empty(0, np.int64)])
    dst = ~dst_keep
    out_idx[dst], out_grad[dst], out_sign[dst] = sub_idx[seg], sub_grad[seg], sub_sign[seg]
    return new_ptr, out_idx, out_grad, out_sign


@njit(inline="always")
def gradient_row(u, x, X, F, ptr, idx, grad, sign, axisymmetric, i):
    """Write F[i] (3, 3) from the displacements u = x - X (n, 2) [m]: row i of
    :func:`apply_gradient` (also the fused element pass of benchmarks/bench_fused.py).
    ``inline="always"``: compiled with the caller's fastmath flags (``apply_gradient``'s serial
    and parallel variants have the same: none). As a separate call it cost 26 ns per element
    against 13 inlined with fastmath (Taylor bar K = 24). The arrays are indexed with unsigned
    integers (``ui``, ``k``, ``j``): numba then emits no negative-index wraparound per access,
    0.76 of the time, bit-identical (docs/performance.md, "Unsigned indices"); note
    ``ui + one``: uint64 + int64 would be a float64 in numba."""
    one = np.uint64(1)
    ui = np.uint64(i)
    uix = u[ui, 0]
    uiy = u[ui, 1]
    g00 = 0.0
    g01 = 0.0
    g10 = 0.0
    g11 = 0.0
    for k in range(np.uint64(ptr[ui]), np.uint64(ptr[ui + one])):
        j = np.uint64(idx[k])
        dux = sign[k] * u[j, 0] - uix
        duy = u[j, 1] - uiy
        g00 += dux * grad[k, 0]
        g01 += dux * grad[k, 1]
        g10 += duy * grad[k, 0]
        g11 += duy * grad[k, 1]
    F[ui, 0, 0] = 1.0 + g00
    F[ui, 0, 1] = g01
    F[ui, 1, 0] = g10
    F[ui, 1, 1] = 1.0 + g11
    F[ui, 0, 2] = 0.0
    F[ui, 1, 2] = 0.0
    F[ui, 2, 0] = 0.0
    F[ui, 2, 1] = 0.0
    F[ui, 2, 2] = x[ui, 0] / X[ui, 0] if axisymmetric else 1.0


def apply_gradient(x, X, F, ptr, idx, grad, sign, params):
    """Write F (n, 3, 3) from positions x; params[0] > 0 in axisymmetry (phase ``strain``).
    A gather (each element reads its stencil, writes only its own F): element-parallel. The
    displacements u = x - X are formed once per element into a scratch array (a row reads u[j],
    16 B, instead of x[j] and X[j] and their difference): F is bit-identical to the gather before
    (docs/performance.md, "Mode H at 1e7 element-steps/s"). No fastmath: fused multiply-adds
    would be 2.5 ns per element faster but change F by round-off, which moves the end of the
    wall contact of tests/test_verification_wall.py by 0.9 % (a grazing re-contact)."""
    axisymmetric = params[0] > 0.0
    n = x.shape[0]
    u = np.empty((n, 2))
    for i in prange(n):
        u[i, 0] = x[i, 0] - X[i, 0]
        u[i, 1] = x[i, 1] - X[i, 1]
    for i in prange(n):
        gradient_row(u, x, X, F, ptr, idx, grad, sign, axisymmetric, i)
    return 0.0


#: the variant the parallel step module calls (engine/codegen.py: ``<kernel>_parallel``); not
#: cached on its own, it is compiled into the cached step module
apply_gradient_parallel = njit(parallel=True)(apply_gradient)
apply_gradient = njit(cache=True)(apply_gradient)


def gradient(ptr, idx, grad, sign, u: np.ndarray) -> np.ndarray:
    """(n, 2, 2) displacement gradient grad_X u from nodal displacements u (n, 2) (numpy)."""
    n = ptr.size - 1
    owner = np.repeat(np.arange(n), np.diff(ptr))
    du = u[idx] * np.column_stack([sign, np.ones_like(sign)]) - u[owner]
    H = np.zeros((n, 2, 2))
    np.add.at(H, owner, du[:, :, None] * grad[:, None, :])
    return H


def _context(lattice):
    from ...interfaces import SetupContext

    X = lattice.positions.copy()
    arrays = {"x": X.copy(), "X": X, "links": lattice.links.copy(), "volume": lattice.volume}
    return SetupContext(scene=None, lattice=lattice, material=None, arrays=arrays, models={})


def gradient_operator(model, lattice) -> dict[str, np.ndarray]:
    """The shared ``strain.*`` arrays (CSR operator, sign, flag) that ``model.setup`` returns."""
    setup = model.setup(_context(lattice))
    return {k: v for k, v in setup.shared.items() if k.startswith("strain.")}


def recover(model, lattice, u: np.ndarray, *, setup=None) -> np.ndarray:
    """F (n, 3, 3) for displacements u (n, 2) [m], through the model's own ``strain`` kernel."""
    ctx = _context(lattice)
    setup = setup if setup is not None else model.setup(ctx)
    arrays = dict(ctx.arrays)
    arrays.update(setup.shared)
    arrays.update({f"self.{k}": v for k, v in setup.arrays.items()})
    arrays["x"] = lattice.positions + np.asarray(u, dtype=np.float64)
    arrays["F"] = np.tile(np.eye(3), (lattice.n_elements, 1, 1))
    for kern in setup.kernels:
        if kern.phase == "strain":
            kern.function(*(arrays[a] for a in kern.args))
    return arrays["F"]


def interior_elements(n: int, links: np.ndarray, intact=None, axis=None) -> np.ndarray:
    """Elements whose own link star and every neighbour's are complete (6 intact links, or for
    the ``axis`` elements of a ring lattice all their links intact: the axis is a symmetry line,
    not a surface): the shape function of such an element reaches no free surface or crack."""
    links = np.asarray(links, dtype=np.int64).reshape(-1, 2)
    total = np.bincount(links.ravel(), minlength=n)
    if intact is not None:
        links = links[np.asarray(intact, dtype=bool)]
    count = np.bincount(links.ravel(), minlength=n)
    full = count >= 6
    if axis is not None:
        on_axis = np.zeros(n, dtype=bool)
        on_axis[np.asarray(axis, dtype=np.int64)] = True
        full |= on_axis & (count == total) & (total >= 4)  # up, down and two outwards
    ok = full.copy()
    np.logical_and.at(ok, links[:, 0], full[links[:, 1]])
    np.logical_and.at(ok, links[:, 1], full[links[:, 0]])
    return np.flatnonzero(ok)


def consistency_residual(ptr, idx, grad, X, volume, axisymmetric: bool) -> np.ndarray:
    """B_j - b_j (n, 2): the integration-consistency residual of the operator at every element,
    B_j = sum_k V_k d(grad u_k)/du_j and b_j = -(V_j / r_j) e_r in axisymmetry, 0 in plane strain
    (the divergence theorem for a shape function off the boundary, docs/theory.md §4.4)."""
    n = X.shape[0]
    owner = np.repeat(np.arange(n), np.diff(ptr))
    B = np.zeros((n, 2))
    np.add.at(B, idx, volume[owner, None] * grad)
    np.add.at(B, owner, -volume[owner, None] * grad)
    if axisymmetric:
        B[:, 0] += volume / X[:, 0]
    return B


def consistent_gradients(ptr, idx, grad, sign, flag, X, volume, axisymmetric: bool,
                         interior: np.ndarray, *, tol: float = 1e-12) -> np.ndarray:
    """The smallest correction of the operator weights (least norm) that makes it
    integration consistent at the ``interior`` elements while keeping every fitted row exact
    for affine fields (sum_k g_k (x) d_k = I): variationally consistent nodal integration
    (Chen, Hillman & Ruter 2013, in its Galerkin form: the same operator gives strains and
    forces, so the forces stay energy consistent), by a sparse direct solve of the normal
    equations. Mirror ghosts are not supported."""
    from scipy.sparse import coo_matrix

    if np.any(sign < 0):
        raise ValueError("consistent integration needs an operator without mirror ghosts")
    n = X.shape[0]
    nnz = idx.size
    owner = np.repeat(np.arange(n), np.diff(ptr))
    # nondimensional: unknowns dg L, exactness rows in d / L, consistency rows in V / V_mean
    L = float(np.median(np.linalg.norm(X[idx] - X[owner], axis=1))) if nnz else 1.0
    vol = volume / float(np.mean(volume))
    d = (X[idx] - X[owner]) / L
    rows, cols, vals = [], [], []
    # (a) affine exactness of every fitted row: sum_k dg_k[b] d_k[a] = 0 (4 per row)
    fitted = flag[owner] < FLAG_NONE
    k = np.flatnonzero(fitted)
    for a in range(2):
        for b in range(2):
            rows.append(4 * owner[k] + 2 * a + b)
            cols.append(2 * k + b)
            vals.append(d[k, a])
    # (b) consistency at the interior elements: sum over the entries that touch j (2 per j)
    pos = np.full(n, -1, dtype=np.int64)
    pos[interior] = np.arange(interior.size)
    base = 4 * n
    for comp in range(2):
        hit = pos[idx] >= 0  # entry k contributes V_owner dg_k to B_idx[k]
        rows.append(base + 2 * pos[idx[hit]] + comp)
        cols.append(2 * np.flatnonzero(hit) + comp)
        vals.append(vol[owner[hit]])
        hit = pos[owner] >= 0  # and -V_owner dg_k to B_owner[k]
        rows.append(base + 2 * pos[owner[hit]] + comp)
        cols.append(2 * np.flatnonzero(hit) + comp)
        vals.append(-vol[owner[hit]])
    A = coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                   shape=(base + 2 * interior.size, 2 * nnz)).tocsr()
    rhs = np.zeros(A.shape[0])
    R = consistency_residual(ptr, idx, grad, X, volume, axisymmetric)
    rhs[base:] = -R[interior].ravel() * L / float(np.mean(volume))
    scale = float(np.abs(rhs).max()) if rhs.size else 0.0
    if scale == 0.0:
        return grad
    sol = least_norm(A, rhs / scale, tol)
    out = grad + sol.reshape(nnz, 2) * scale / L
    return exact_rows(out, owner, d * L, flag < FLAG_NONE)


def least_norm(A, b, tol: float) -> np.ndarray:
    """The least-norm solution x = A^T lam of A x = b, (A A^T + eps I) lam = b by a sparse
    direct solve (the tiny eps = tol x max diag regularises redundant constraints) with two
    steps of iterative refinement against the regularisation."""
    from scipy.sparse import identity
    from scipy.sparse.linalg import splu

    AAt = (A @ A.T).tocsc()
    eps = tol * float(AAt.diagonal().max())
    lu = splu(AAt + eps * identity(AAt.shape[0], format="csc"))
    sol = A.T @ lu.solve(b)
    for _ in range(2):
        sol += A.T @ lu.solve(b - A @ sol)
    return sol


def exact_rows(grad, owner, d, ok) -> np.ndarray:
    """Gradient weights made exact for affine fields to round-off, row by row (after a
    correction): g_k <- M_i^-1 g_k with M_i = sum_k g_k (x) d_k (d the link vectors), on the
    rows ``ok``; the others unchanged."""
    n, dim = ok.size, grad.shape[1]
    M = np.zeros((n, dim, dim))
    np.add.at(M, owner, grad[:, :, None] * d[:, None, :])
    Minv = np.tile(np.eye(dim), (n, 1, 1))
    Minv[ok] = np.linalg.inv(M[ok])
    return np.einsum("kab,kb->ka", Minv[owner], grad)
