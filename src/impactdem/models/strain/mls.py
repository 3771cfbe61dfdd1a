"""Strain recovery ``mls``: moving least squares over the visible intact-link neighbourhood.

Reference: docs/physics.md §3.1-3.5. At element i the MLS approximant with the *shifted and scaled*
basis p(xi), xi = (X_J - X_i)/h (h = support radius d_i), has the moment matrix
A = sum_J W_J p(xi_J) p(xi_J)^T over the support nodes J (i itself, the visible neighbours and, in
axisymmetry with ``axis = "mirror"``, the mirror ghosts (-r_j, z_j) carrying (-u_r,j, u_z,j)).
Scaling makes cond(A) a property of the stencil shape only, so one ``cond_limit`` works at
every lattice spacing; the shape functions themselves do not depend on the shift or scale.

Derivatives at X_i (gamma form, one factorisation of A, physics.md §3.1):

- ``full``:    A gamma = p(0) = e1,  A gamma_k = p_,k - A_,k gamma,
               dphi_J/dx_k = gamma_k . p_J W_J + gamma . p_J W_J,k   (A_,k = sum W_J,k p_J p_J^T);
- ``diffuse``: dphi_J/dx_k = (A^-1 p_J)_(1+k) W_J / h (the fitted slope; drops the W_,k terms).

Both reproduce every polynomial of the basis exactly. Since sum_J dphi_J = 0 (the constant is in
the basis), the gradient is sum_{J != i} (u_J - u_i) (x) dphi_J(X_i): exactly the CSR operator
(operator.py) with g = dphi_J(X_i) and the ghost sign; the self term is implied.

Weights W_J = w(q) rho_J, q = |X_J - X_i|/d_i (the support belongs to the evaluation point and is
held fixed when differentiating). ``ring_weight`` (axisymmetry only) multiplies by rho_J = mean
radius (r_i + r_j)/2 (``mean``, the r-bar of least-squares ``ring``) or the node radius r_j
(``node``); a ghost carries the radius of its own ring, r_j.

Fallback: the fit at an element is rejected when it has fewer than m + 1 nodes with W > 0 (no
redundancy; m = 3 linear, 6 quadratic) or cond(A) > cond_limit (collinear nodes for linear, nodes
on or near one conic for quadratic; defaults 1e8 linear, 1e5 quadratic, see COND_LIMIT_*).
Quadratic falls back to linear (flag 1), linear to none (flag 2, zero weights). Counts are
reported in ``Setup.derived``.

Neighbour sets are the visible intact-link neighbourhoods (operator.visible_neighbours). When
links break, :meth:`MLS.update` recomputes only the rows whose support contains both ends of a
broken link and splices them into the operator (equal to a full rebuild).

Integration consistency (axisymmetry, benchmarks/bench_strain.py): on a regular lattice the
unweighted MLS operator is translation invariant in the bulk, hence sum_k V_k grad phi_i(X_k) =
-(V_i/r_i) e_r exactly there; ring weighting breaks that (1e-4) and no MLS option is consistent in
the column next to the axis (residual 0.2-0.7 of V_i/r_i), unlike least-squares ``ring``.
"""

from __future__ import annotations

import math

import attrs
import numpy as np
from numba import njit

from ...interfaces import Kernel, Model, Setup, SetupContext
from ...params import in_range, param, positive
from .operator import (
    FLAG_DEGRADED,
    FLAG_NONE,
    affected_elements,
    apply_gradient,
    splice_rows,
    visible_neighbours,
)

WEIGHTS = {"cubic-spline": 0, "quartic-spline": 1, "gaussian": 2}
RING_WEIGHTS = {"none": 0, "mean": 1, "node": 2}
#: Default support radius d_m / L (L = 2R, physics.md §3.3).
DEFAULT_SUPPORT = {"linear": 2.0, "quadratic": 2.05}
#: Default limits on cond(A) (scaled basis). 1e8 is physics.md §3.3's flag level; it is kept for
#: the linear fit, where cond(A) grows only for nearly collinear stencils. A quadratic fit on a
#: nearly co-conic stencil (e.g. a perturbed two-column strip) passes 1e8 with shape-function
#: gradients ~200/L, which amplify rounding of u to ~1e-10 strain; bulk and free-edge quadratic
#: stencils have cond(A) = 30 - 3e3, so 1e5 rejects only such near-degenerate fits.
COND_LIMIT_LINEAR, COND_LIMIT_QUADRATIC = 1e8, 1e5
#: An element is "near a free edge" when the centroid of its support nodes is off X_i by more than
#: this fraction of the support radius (0 in the bulk of a regular lattice, < 0.03 at 30 %
#: perturbation; about 0.3 at a straight free edge). Only used when ``edge_support > 1``.
EDGE_OFFSET = 0.1


@njit(cache=True)
def _weight(q, code, alpha):
    """w(q) and dw/dq for q = |x - x_J| / d (physics.md §3.2); zero for q >= 1."""
    if q >= 1.0:
        return 0.0, 0.0
    if code == 0:
        if q <= 0.5:
            return 2.0 / 3.0 - 4.0 * q * q + 4.0 * q ** 3, -8.0 * q + 12.0 * q * q
        return (4.0 / 3.0 - 4.0 * q + 4.0 * q * q - 4.0 / 3.0 * q ** 3,
                -4.0 + 8.0 * q - 4.0 * q * q)
    if code == 1:
        return (1.0 - 6.0 * q * q + 8.0 * q ** 3 - 3.0 * q ** 4,
                -12.0 * q + 24.0 * q * q - 12.0 * q ** 3)
    c = math.exp(-1.0 / (alpha * alpha))
    e = math.exp(-(q / alpha) ** 2)
    return (e - c) / (1.0 - c), -2.0 * q / (alpha * alpha) * e / (1.0 - c)


def weight_function(q, kind: str = "cubic-spline", alpha: float = 0.3):
    """(w, dw/dq) of the named weight at q (array), for plots and tests."""
    q = np.asarray(q, dtype=np.float64)
    out = np.array([_weight(float(v), WEIGHTS[kind], alpha) for v in q.ravel()])
    return out[:, 0].reshape(q.shape), out[:, 1].reshape(q.shape)


@njit(cache=True)
def _basis(xx, yy, m, p):
    p[0] = 1.0
    p[1] = xx
    p[2] = yy
    if m == 6:
        p[3] = xx * xx
        p[4] = xx * yy
        p[5] = yy * yy


@njit(cache=True)
def _mls_rows(X, rows, ptr, idx, sign, radius, m_req, wcode, alpha, full, ring, cond_lin,
              cond_quad, grad, flag, cond):
    """Fill grad (nnz, 2) for the CSR rows ``rows`` (entries ptr[r]..ptr[r+1]), flag and cond."""
    kmax = 1
    for r in range(rows.size):
        kmax = max(kmax, ptr[r + 1] - ptr[r] + 1)
    P = np.zeros((kmax, 6))
    W = np.zeros(kmax)
    dW = np.zeros((kmax, 2))
    p = np.zeros(6)
    for r in range(rows.size):
        i = rows[r]
        h = radius[i]
        k0 = ptr[r]
        nn = ptr[r + 1] - k0 + 1
        ri = X[i, 0]
        count = 0
        for t in range(nn):
            if t == 0:
                j = i
                s = 1.0
            else:
                j = idx[k0 + t - 1]
                s = sign[k0 + t - 1]
            xx = (s * X[j, 0] - X[i, 0]) / h
            yy = (X[j, 1] - X[i, 1]) / h
            q = math.sqrt(xx * xx + yy * yy)
            w, dwq = _weight(q, wcode, alpha)
            wx = 0.0
            wy = 0.0
            if q > 0.0:
                wx = -dwq * xx / (h * q)
                wy = -dwq * yy / (h * q)
            rho = 1.0
            drho = 0.0
            if ring == 1:
                rho = 0.5 * (ri + X[j, 0])
                drho = 0.5
            elif ring == 2:
                rho = X[j, 0]
            W[t] = w * rho
            dW[t, 0] = wx * rho + w * drho
            dW[t, 1] = wy * rho
            if W[t] > 0.0:
                count += 1
            _basis(xx, yy, 6, p)
            for a in range(6):
                P[t, a] = p[a]
        done = False
        m = m_req
        while m >= 3 and not done:
            if count >= m + 1:
                A = np.zeros((m, m))
                for t in range(nn):
                    for a in range(m):
                        for b in range(m):
                            A[a, b] += W[t] * P[t, a] * P[t, b]
                ev = np.linalg.eigvalsh(A)
                if ev[0] > ev[m - 1] / (cond_quad if m == 6 else cond_lin):
                    cond[i] = ev[m - 1] / ev[0]
                    rhs = np.zeros((m, 3))
                    if full:
                        rhs[0, 0] = 1.0
                        gam = np.linalg.solve(A, rhs[:, :1].copy())
                        for k in range(2):
                            Ak = np.zeros((m, m))
                            for t in range(nn):
                                for a in range(m):
                                    for b in range(m):
                                        Ak[a, b] += dW[t, k] * P[t, a] * P[t, b]
                            v = -Ak @ gam[:, 0]
                            v[1 + k] += 1.0 / h
                            rhs[:, 1 + k] = v
                        G = np.linalg.solve(A, rhs[:, 1:].copy())
                        for t in range(1, nn):
                            gp = 0.0
                            for a in range(m):
                                gp += gam[a, 0] * P[t, a]
                            for k in range(2):
                                gk = 0.0
                                for a in range(m):
                                    gk += G[a, k] * P[t, a]
                                grad[k0 + t - 1, k] = gk * W[t] + gp * dW[t, k]
                    else:
                        rhs[1, 1] = 1.0 / h
                        rhs[2, 2] = 1.0 / h
                        G = np.linalg.solve(A, rhs[:, 1:].copy())
                        for t in range(1, nn):
                            for k in range(2):
                                gk = 0.0
                                for a in range(m):
                                    gk += G[a, k] * P[t, a]
                                grad[k0 + t - 1, k] = gk * W[t]
                    flag[i] = 0 if m == m_req else FLAG_DEGRADED
                    done = True
            m -= 3
        if not done:
            flag[i] = FLAG_NONE
            cond[i] = np.inf
            for t in range(1, nn):
                grad[k0 + t - 1, 0] = 0.0
                grad[k0 + t - 1, 1] = 0.0


@attrs.frozen
class MLSOperator:
    """The CSR operator (operator.py) plus what produced it: support radius [m] and cond(A)."""

    ptr: np.ndarray
    idx: np.ndarray
    grad: np.ndarray
    sign: np.ndarray
    flag: np.ndarray
    radius: np.ndarray
    cond: np.ndarray

    def shared(self) -> dict[str, np.ndarray]:
        return {"strain.ptr": self.ptr, "strain.idx": self.idx, "strain.grad": self.grad,
                "strain.sign": self.sign, "strain.flag": self.flag}


def _edge_rows(X, ptr, idx, sign, radius):
    """Rows whose support-node centroid (self, neighbours, ghosts) is off-centre (free edge)."""
    n = ptr.size - 1
    owner = np.repeat(np.arange(n), np.diff(ptr))
    pos = X[idx].copy()
    pos[:, 0] *= sign
    off = np.zeros((n, 2))
    np.add.at(off, owner, pos - X[owner])
    off /= (np.diff(ptr) + 1)[:, None]
    return np.flatnonzero(np.hypot(off[:, 0], off[:, 1]) > EDGE_OFFSET * radius)


@attrs.frozen
class MLS(Model):
    """Moving least squares (linear or quadratic basis) over visible intact-link neighbours."""

    kind = "strain_recovery"
    name = "mls"

    basis: str = param("linear", doc="polynomial basis (linear: m = 3, quadratic: m = 6)",
                       choices=("linear", "quadratic"))
    weight: str = param("cubic-spline", doc="weight function w(q), q = distance / support",
                        choices=tuple(WEIGHTS))
    support: float | None = param(
        None, units="1", doc="support radius d_m as a multiple of the lattice spacing L = 2R "
        "(default 2.0 linear, 2.05 quadratic)", validator=lambda i, a, v: None if v is None
        else in_range(1.0, 10.0, lo_open=True)(i, a, v))
    edge_support: float = param(1.0, units="1", doc="support factor near free edges and cracks "
                                "(e.g. 1.25 gives 2.5 L for quadratic)",
                                validator=in_range(1.0, 4.0))
    derivatives: str = param("full", doc="full MLS derivatives or diffuse (fitted slope)",
                             choices=("full", "diffuse"))
    axis: str = param("mirror", doc="axisymmetry: mirror ghosts (-r_j, z_j) with u_r odd and u_z "
                      "even, or none", choices=("mirror", "none"))
    ring_weight: str = param("none", doc="axisymmetry: multiply w by the mean link radius (mean) "
                             "or the neighbour radius (node)", choices=tuple(RING_WEIGHTS))
    gaussian_alpha: float = param(0.3, units="1", doc="width of the gaussian weight (in q)",
                                  validator=in_range(0.05, 1.0))
    cond_limit: float | None = param(
        None, units="1", doc="largest accepted cond(A) (default 1e8 linear, 1e5 quadratic)",
        validator=lambda i, a, v: None if v is None else positive(i, a, v))

    @property
    def consistency_order(self) -> int:
        """Degree of the polynomials reproduced exactly (1 linear, 2 quadratic)."""
        return 2 if self.basis == "quadratic" else 1

    def cond_limits(self) -> tuple[float, float]:
        """(linear, quadratic) limits on cond(A) above which the fit is rejected."""
        if self.cond_limit is not None:
            return float(self.cond_limit), float(self.cond_limit)
        return COND_LIMIT_LINEAR, COND_LIMIT_QUADRATIC

    def support_factor(self) -> float:
        return DEFAULT_SUPPORT[self.basis] if self.support is None else float(self.support)

    def operator(self, lattice, *, intact=None) -> MLSOperator:
        """Build the operator for the whole lattice (reference configuration, TL)."""
        X = lattice.positions
        n = lattice.n_elements
        radius = np.full(n, self.support_factor() * 2.0 * lattice.section_radius)
        mirror = lattice.axisymmetric and self.axis == "mirror"
        ptr, idx, sign = visible_neighbours(X, lattice.links, radius, intact=intact, mirror=mirror)
        if self.edge_support > 1.0:
            rows = _edge_rows(X, ptr, idx, sign, radius)
            radius[rows] *= self.edge_support
            sub = visible_neighbours(X, lattice.links, radius, intact=intact, mirror=mirror,
                                     elements=rows)
            ptr, idx, _, sign = splice_rows(ptr, idx, np.zeros((idx.size, 2)), sign, rows,
                                            sub[0], sub[1], np.zeros((sub[1].size, 2)), sub[2])
        return self._weights(lattice, ptr, idx, sign, radius, np.arange(n))

    def update(self, lattice, op: MLSOperator, intact, broken_links) -> MLSOperator:
        """Operator after ``broken_links`` (m, 2) broke: recompute only the affected rows."""
        X = lattice.positions
        rows = affected_elements(X, op.radius, broken_links)
        if rows.size == 0:
            return op
        mirror = lattice.axisymmetric and self.axis == "mirror"
        radius = op.radius.copy()
        sub_ptr, sub_idx, sub_sign = visible_neighbours(X, lattice.links, radius, intact=intact,
                                                        mirror=mirror, elements=rows)
        sub = self._weights(lattice, sub_ptr, sub_idx, sub_sign, radius, rows)
        ptr, idx, grad, sign = splice_rows(op.ptr, op.idx, op.grad, op.sign, rows, sub.ptr,
                                           sub.idx, sub.grad, sub.sign)
        flag, cond = op.flag.copy(), op.cond.copy()
        flag[rows], cond[rows] = sub.flag[rows], sub.cond[rows]
        return MLSOperator(ptr, idx, grad, sign, flag, radius, cond)

    def rebuild(self, lattice, arrays, intact, broken_links) -> dict:
        """Operator arrays after ``broken_links`` broke (:meth:`update` on the current one)."""
        op = MLSOperator(*(arrays[f"strain.{k}"] for k in ("ptr", "idx", "grad", "sign",
                                                           "flag")),
                         arrays["strain_recovery.radius"], arrays["strain_recovery.cond"])
        new = self.update(lattice, op, intact, broken_links)
        out = new.shared()
        out.update({"strain_recovery.radius": new.radius, "strain_recovery.cond": new.cond})
        return out

    def _weights(self, lattice, ptr, idx, sign, radius, rows) -> MLSOperator:
        n = lattice.n_elements
        grad = np.zeros((idx.size, 2))
        flag = np.zeros(n, dtype=np.int8)
        cond = np.zeros(n)
        ring = RING_WEIGHTS[self.ring_weight] if lattice.axisymmetric else 0
        _mls_rows(np.ascontiguousarray(lattice.positions, dtype=np.float64),
                  np.asarray(rows, np.int64), ptr, idx, sign, radius,
                  6 if self.basis == "quadratic" else 3, WEIGHTS[self.weight],
                  float(self.gaussian_alpha), self.derivatives == "full", ring,
                  *self.cond_limits(), grad, flag, cond)
        return MLSOperator(ptr, idx, grad, sign, flag, radius, cond)

    def setup(self, ctx: SetupContext) -> Setup:
        lat = ctx.lattice
        op = self.operator(lat)
        shared = op.shared()
        shared["F"] = np.tile(np.eye(3), (lat.n_elements, 1, 1))
        params = np.array([1.0 if lat.axisymmetric else 0.0])
        kernel = Kernel("strain", apply_gradient,
                        ("x", "X", "F", "strain.ptr", "strain.idx", "strain.grad", "strain.sign",
                         "self.params"))
        counts = np.bincount(op.flag, minlength=3)
        ok = op.flag < FLAG_NONE
        derived = {"strain fits (requested/degraded/none)": tuple(int(c) for c in counts[:3]),
                   "support radius (min/max) [m]": (float(op.radius.min()),
                                                    float(op.radius.max())),
                   "cond(A) max": float(op.cond[ok].max()) if ok.any() else math.inf,
                   "operator nnz per element": float(op.idx.size / max(lat.n_elements, 1))}
        return Setup(arrays={"params": params, "radius": op.radius, "cond": op.cond},
                     state=("radius", "cond"),
                     shared=shared, kernels=[kernel], derived=derived)


MODELS = (MLS,)
