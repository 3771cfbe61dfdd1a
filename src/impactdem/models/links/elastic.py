"""Link law ``elastic``: the paper's eq. (1) half-link springs in series (docs/theory.md §2).

Half-link of element i (centre to contact point): kappa_i = E A_i / (3 R^2 (1+nu)(1-2nu)) per unit
out-of-plane measure, A_i the cell area (eq. (1) with V_i = A_i t). The link is the two halves in
series, k = kappa_i kappa_j / (kappa_i + kappa_j), times the out-of-plane measure of the link: the
thickness in plane strain, the circumference 2 pi r_mid at the contact point for rings. Tangential
k_s = (1 - 4 nu) k_n. Normal force on the objective stretch |x_j - x_i| - L0, tangential force on
the
relative displacement along the reference link normal s0.

In axisymmetry the links carry only the in-plane (plane-strain) energy; the element adds the hoop
energy V_i [(lambda/2 + mu) eps_tt^2 + lambda eps_tt tr2(eps)] with eps_tt = r/r0 - 1 and tr2(eps)
from
the strain recovery operator, differentiated exactly (hoop force plus hoop/in-plane coupling),
so that uniform radial expansion is force-free (theory.md §3).
"""

from __future__ import annotations

import math

import attrs
import numpy as np
from numba import njit, prange

from ...engine.parallel_scatter import scatter_dEdF_scheduled
from ...engine.schedule import pack_rows_schedule
from ...interfaces import Kernel, Model, Setup, SetupContext
from .hoop import add_hoop, add_hoop_parallel
from .scatter import scatter_dEdF


def half_link_stiffness(E: float, nu: float, cell_area, R: float):
    """Eq. (1) per unit out-of-plane measure: E A / (3 R^2 (1+nu)(1-2nu)) [N/m per m]."""
    return E * np.asarray(cell_area) / (3.0 * R * R * (1.0 + nu) * (1.0 - 2.0 * nu))


def mindlin_ratio(poisson_ratio) -> float:
    """Mindlin's tangential / normal contact stiffness 2(1 - nu)/(2 - nu); for several
    materials (an (n,) array of nu) the largest, so that the stable-step bound holds."""
    nu = np.asarray(poisson_ratio, dtype=float)
    return float(np.max(2.0 * (1.0 - nu) / (2.0 - nu)))


def link_stiffness(lattice, E: float, nu: float, *, full_cells: bool = True) -> np.ndarray:
    """Series normal stiffness k_n of every link [N/m]."""
    area = np.full(lattice.n_elements, 2.0 * math.sqrt(3.0) * lattice.section_radius ** 2)
    if not full_cells:
        area = lattice.cell_area
    kappa = half_link_stiffness(E, nu, area, lattice.section_radius)
    ki, kj = kappa[lattice.links[:, 0]], kappa[lattice.links[:, 1]]
    return ki * kj / (ki + kj) * lattice.link_ring_factor()


@njit(inline="always")
def elastic_link(l, i, j, dx, dy, d, table):
    """Normal + tangential spring of link l (the engine writes the loop around it); table columns:
    k_n, k_s, L0, s0x, s0y, X0x, X0y (X0 = X_j - X_i, the reference link vector). Returns the
    force on i and the link energy. It reads the table at l only (``blockwise``: the engine
    vectorises it); the table is indexed with an unsigned copy of l (no negative-index
    wraparound per access: docs/performance.md, "The link loop in blocks")."""
    ul = np.uint64(l)
    kn = table[ul, 0]
    ks = table[ul, 1]
    dn = d - table[ul, 2]
    us = (dx - table[ul, 5]) * table[ul, 3] + (dy - table[ul, 6]) * table[ul, 4]
    fn = kn * dn / d
    fs = ks * us
    return (fn * dx + fs * table[ul, 3], fn * dy + fs * table[ul, 4],
            0.5 * (kn * dn * dn + ks * us * us))


@njit  # calls helpers from other modules: cached inside the generated step (codegen)
def hoop_forces(x, X, f, volume, F, ptr, idx, grad, sign, T, params, rows):
    """Hoop energy of ring elements and its exact gradient; params: lambda, mu [Pa]. ``rows``:
    the packed row schedule of the operator (the parallel variant's)."""
    T[:, :, :] = 0.0
    e = add_hoop(x, X, f, volume, F, T, params[0], params[1])
    scatter_dEdF(f, T, ptr, idx, grad, sign)
    return e


@njit(parallel=True)
def hoop_forces_parallel(x, X, f, volume, F, ptr, idx, grad, sign, T, params, rows):
    """:func:`hoop_forces` for the parallel step module: the hoop terms element-parallel, the
    scatter in the race-free row colours of ``rows`` (engine/parallel_scatter.py). Forces
    bit-identical for any thread count, equal to the serial kernel's to round-off."""
    for i in prange(T.shape[0]):
        T[i, ...] = 0.0
    e = add_hoop_parallel(x, X, f, volume, F, T, params[0], params[1])
    scatter_dEdF_scheduled(f, T, ptr, idx, grad, sign, rows)
    return e


@attrs.frozen
class ElasticLinks(Model):
    """Paper eq. (1) normal + tangential springs (series half-links); stable only for nu <= 1/4."""

    kind = "link_law"
    name = "elastic"
    #: Stable range of Poisson's ratio with free surfaces (docs/theory.md §2.2).
    stable_nu = (-1.0, 0.25)
    #: The tangential springs act on the relative displacement: rigid rotation loads them.
    objective = False

    def needs_strain_recovery(self, space: str) -> bool:
        return space == "axisymmetric"

    def min_intact_links(self, space: str) -> int:
        """Intact links an element needs to keep its strain fit after failure. In axisymmetry
        the hoop coupling lambda e_t tr2(e) is positive only with the full link star around it
        (the in-plane links supply the tr2 stiffness), so any broken link ends the coupling
        (measured: unstable otherwise, docs/theory.md §9)."""
        return 6 if space == "axisymmetric" else 0  # plane strain: F unused by the links

    def validate(self, scene) -> None:
        self.refuse_unstable_nu(scene, "uses pairwise shear springs k_s = (1 - 4 nu) k_n, which "
                                "are negative for nu > 1/4 and make any body with a free "
                                "surface unstable (docs/theory.md §2.2)")

    def setup(self, ctx: SetupContext) -> Setup:
        lat, mat = ctx.lattice, ctx.material
        E, nu = mat.youngs_modulus, mat.poisson_ratio
        X, links = lat.positions, lat.links
        d = X[links[:, 1]] - X[links[:, 0]]
        L0 = np.linalg.norm(d, axis=1)
        kn = link_stiffness(lat, E, nu)
        # column-major: the loop reads each column as a stream (bit-identical, faster at 1e6
        # links; docs/performance.md, "The link loop in blocks"). No fastmath: the serial and
        # the parallel module would then differ by round-off (and so would their stable dt)
        # X0 = X_j - X_i stored per link (the same subtraction as in the loop: bit-identical),
        # so the law reads nothing through i, j and runs blockwise
        table = np.asfortranarray(np.column_stack([kn, (1.0 - 4.0 * nu) * kn, L0, -d[:, 1] / L0,
                                                   d[:, 0] / L0, d[:, 0], d[:, 1]]))
        kernels = [Kernel("link", elastic_link, ("self.table",), blockwise=True)]
        arrays = {"table": table}
        shared = {}
        if lat.axisymmetric:
            arrays["params"] = np.array([mat.lame_lambda, mat.shear_modulus])
            arrays["dEdF"] = np.zeros((lat.n_elements, 2, 2))
            kernels.append(Kernel("internal", hoop_forces,
                                  ("x", "X", "f", "volume", "F", "strain.ptr", "strain.idx",
                                   "strain.grad", "strain.sign", "self.dEdF",
                                   "self.params", "strain.rows")))
            # the race-free row schedule of the operator, as mls-stress shares it
            shared = {"strain.rows": pack_rows_schedule(ctx.arrays["strain.ptr"],
                                                        ctx.arrays["strain.idx"])}
        derived = {"k_n (link, min/max) [N/m]": (float(kn.min()), float(kn.max()))
                   if kn.size else (0.0, 0.0),
                   "k_s/k_n": 1.0 - 4.0 * nu}
        return Setup(arrays=arrays, kernels=kernels, derived=derived, state=(), shared=shared)
MODELS = (ElasticLinks,)
