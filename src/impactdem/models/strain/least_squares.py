"""Strain recovery ``least-squares``: a linear fit of the link neighbours' displacements.

The weighted least-squares gradient at element i minimises sum_j w_ij |u_j - u_i - H d_ij|^2 over
the intact-link neighbours, so H = sum_j (u_j - u_i) (x) g_ij with g_ij = w_ij M_i^-1 d_ij and
M_i = sum_j w_ij d_ij d_ij^T (docs/theory.md §4). It reproduces any affine field exactly.

Elements with fewer than two neighbours, or neighbours on one line, get no fit: zero weights
and ``strain.flag`` = 2 (level code, operator.py).

Weights: ``uniform`` (w = 1), or ``ring`` (w_ij = mean radius of the link, r_bar_ij). In
axisymmetry on the *regular* lattice the ring weight makes the operator integration consistent:
sum_k V_k dtr(eps_k)/du_i = -V_i/r_i e_r at every element off the free surface, including the
column next to the axis (uniform weights: 5/4 of it in the first two columns), which is what makes
a uniform radial expansion force-free in the energy-consistent hoop coupling (theory.md §3.3).
On a perturbed lattice no plain nodal operator is (residual O(1) at 10 % perturbation, see
benchmarks/bench_strain.py); ``integration`` corrects the weights by the least-norm change that
restores consistency at every interior element while keeping the fit exact for affine fields
(variationally consistent integration, operator.consistent_gradients).
"""

from __future__ import annotations

import attrs
import numpy as np

from ...interfaces import Kernel, Model, Setup, SetupContext
from ...params import param
from .operator import (
    FLAG_NONE,
    apply_gradient,
    consistency_residual,
    consistent_gradients,
    interior_elements,
    neighbour_csr_links,
)

#: Elements whose moment matrix has a condition number above this are flagged.
COND_LIMIT = 1e8
#: ``integration = "auto"`` corrects the operator when its interior consistency residual exceeds
#: this fraction of V/r (axisymmetry) or V/R (plane strain); the regular lattice is at 1e-15.
AUTO_CONSISTENCY = 1e-9


def least_squares_operator(X: np.ndarray, links: np.ndarray, weight: np.ndarray | None = None,
                           *, intact: np.ndarray | None = None, cond_limit: float = COND_LIMIT):
    """(ptr, idx, grad, flag) for the weighted least-squares gradient over intact link neighbours.

    ``weight`` is per link (None: uniform), ``intact`` a per-link bool mask (None: all). ``flag``
    is 2 (FLAG_NONE) where the fit is singular or badly conditioned (fewer than 2 neighbours, or
    all neighbours on one line through X_i, cond > ``cond_limit``); those elements get zero
    weights (no in-plane strain recovered). Vectorised: ~0.1 s for 1e5 elements.
    """
    n = X.shape[0]
    ptr, idx, lid = neighbour_csr_links(n, links, intact)
    owner = np.repeat(np.arange(n), np.diff(ptr))
    d = X[idx] - X[owner]
    w = np.ones(idx.size) if weight is None else np.asarray(weight, dtype=np.float64)[lid]
    M = np.zeros((n, 2, 2))
    np.add.at(M, owner, w[:, None, None] * d[:, :, None] * d[:, None, :])
    # eigenvalues of the symmetric 2x2 moment matrices in closed form
    mean = 0.5 * (M[:, 0, 0] + M[:, 1, 1])
    rad = np.hypot(0.5 * (M[:, 0, 0] - M[:, 1, 1]), M[:, 0, 1])
    lo, hi = mean - rad, mean + rad
    bad = (np.diff(ptr) < 2) | ~(lo > hi / cond_limit)
    det = M[:, 0, 0] * M[:, 1, 1] - M[:, 0, 1] ** 2
    Minv = np.zeros_like(M)
    good = ~bad
    Minv[good, 0, 0] = M[good, 1, 1] / det[good]
    Minv[good, 1, 1] = M[good, 0, 0] / det[good]
    Minv[good, 0, 1] = Minv[good, 1, 0] = -M[good, 0, 1] / det[good]
    flag = np.where(bad, FLAG_NONE, 0).astype(np.int8)
    grad = w[:, None] * np.einsum("kab,kb->ka", Minv[owner], d)
    return ptr, idx, grad, flag


@attrs.frozen
class LeastSquares(Model):
    """Linear least-squares fit of the link neighbours (exact for affine fields)."""

    kind = "strain_recovery"
    name = "least-squares"
    #: Degree of the polynomials reproduced exactly (read by the conformance kit).
    consistency_order = 1

    weighting: str = param("auto", doc="neighbour weights: ring (mean link radius, "
                           "integration-consistent in axisymmetry), uniform, or auto (ring in "
                           "axisymmetry, uniform in plane strain)",
                           choices=("auto", "ring", "uniform"))
    integration: str = param("auto", doc="consistent: correct the weights (least norm) so that "
                             "the nodal integration passes the patch test on any lattice "
                             "(perturbed, cracked; docs/theory.md §4.4); nodal: the plain fit; "
                             "auto: consistent where the plain fit is not (1e-9 of V/r)",
                             choices=("auto", "consistent", "nodal"))

    def _weight(self, lat):
        mode = self.weighting
        if mode == "auto":
            mode = "ring" if lat.axisymmetric else "uniform"
        if mode == "ring" and lat.axisymmetric:
            r = lat.positions[:, 0]
            return 0.5 * (r[lat.links[:, 0]] + r[lat.links[:, 1]])
        return None

    def operator(self, lattice, intact=None):
        """(ptr, idx, grad, flag) over the intact links, integration-corrected as asked."""
        X, links = lattice.positions, lattice.links
        ptr, idx, grad, flag = least_squares_operator(X, links, self._weight(lattice),
                                                      intact=intact)
        if self.integration == "nodal" or idx.size == 0:
            return ptr, idx, grad, flag
        interior = interior_elements(lattice.n_elements, links, intact,
                                     lattice.faces.get("axis") if lattice.axisymmetric else None)
        res = consistency_residual(ptr, idx, grad, X, lattice.volume, lattice.axisymmetric)
        scale = lattice.volume / (X[:, 0] if lattice.axisymmetric else lattice.section_radius)
        if self.integration == "consistent" or (
                interior.size and np.max(np.abs(res[interior]).max(axis=1)
                                         / scale[interior]) > AUTO_CONSISTENCY):
            grad = consistent_gradients(ptr, idx, grad, np.ones(idx.size), flag, X,
                                        lattice.volume, lattice.axisymmetric, interior)
        return ptr, idx, grad, flag

    def rebuild(self, lattice, arrays, intact, broken_links) -> dict:
        """The operator over the intact links after ``broken_links`` broke (full vectorised
        rebuild, ~0.1 s per 1e5 elements, and the integration correction over the new interior:
        crack faces are free surfaces)."""
        ptr, idx, grad, flag = self.operator(lattice, intact)
        return {"strain.ptr": ptr, "strain.idx": idx, "strain.grad": grad,
                "strain.sign": np.ones(idx.size), "strain.flag": flag}

    def setup(self, ctx: SetupContext) -> Setup:
        lat = ctx.lattice
        ptr, idx, grad, flag = self.operator(lat)
        shared = {"strain.ptr": ptr, "strain.idx": idx, "strain.grad": grad,
                  "strain.sign": np.ones(idx.size),
                  "strain.flag": flag, "F": np.tile(np.eye(3), (lat.n_elements, 1, 1))}
        params = np.array([1.0 if lat.axisymmetric else 0.0])
        kernel = Kernel("strain", apply_gradient,
                        ("x", "X", "F", "strain.ptr", "strain.idx", "strain.grad", "strain.sign",
                         "self.params"))
        return Setup(arrays={"params": params}, shared=shared, kernels=[kernel], state=(),
                     derived={"flagged elements": int(np.count_nonzero(flag))})
MODELS = (LeastSquares,)
