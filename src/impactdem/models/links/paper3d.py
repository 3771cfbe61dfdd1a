"""Link law ``paper-3d``: the paper's normal + tangential springs on the 3D FCC lattice
(docs/theory.md §11.2).

Every link is a normal spring on the objective stretch |x_j - x_i| - L0 and a tangential spring
on the relative displacement projected on the plane normal to the reference link,
w = (I - n0 n0)(u_j - u_i), as the 2D law ``elastic`` (the paper's eq. (1) without plasticity).
Stiffnesses from E and nu by matching the orientation mean (Voigt average) of the lattice's
Cauchy-Born tensor to the isotropic one:

    k_n = E L / (2 sqrt(2) (1 - 2 nu)),    k_s / k_n = (1 - 4 nu) / (1 + nu),

L = 2R the link length, times the link weight (1/2 for links in a planar boundary or symmetry
plane). The lattice's actual tensor is cubic, C11 = (k_n + k_s)/h, C12 = (k_n - k_s)/(2h),
C44 = (k_n + k_s)/(2h), h = L/sqrt(2): isotropic only at nu = 0 (k_s = k_n); and the tangential
spring is not objective (a rigid rotation loads it), which adds 4 c k_s |W|^2 to the energy
density (W the spin, c = 1/(4h)) and stiffens shear waves (+41 % in c_S at nu = 0, as in 2D).
Stable only for nu <= 1/4 (k_s >= 0).
"""

from __future__ import annotations

import math

import attrs
import numpy as np
from numba import njit

from ...errors import ModelError
from ...interfaces import Kernel, Model, Setup, SetupContext


def normal_stiffness(E: float, nu: float, L: float) -> float:
    """Normal link stiffness k_n = E L / (2 sqrt(2) (1 - 2 nu)) [N/m] of the FCC lattice with
    link length L [m] (orientation-mean match, docs/theory.md §11.2)."""
    return E * L / (2.0 * math.sqrt(2.0) * (1.0 - 2.0 * nu))


def shear_ratio(nu: float) -> float:
    """k_s / k_n = (1 - 4 nu) / (1 + nu)."""
    return (1.0 - 4.0 * nu) / (1.0 + nu)


def cubic_constants(kn: float, ks: float, h: float) -> tuple[float, float, float]:
    """(C11, C12, C44) [Pa] of the FCC spring lattice (strain part; spin term excluded)."""
    return (kn + ks) / h, (kn - ks) / (2.0 * h), (kn + ks) / (2.0 * h)


@njit(inline="always")
def spring3(l, i, j, dx, dy, dz, d, table):
    """Normal + tangential spring of link l (the engine writes the loop). table columns: k_n,
    k_s (weighted), L0, n0x, n0y, n0z, X0x, X0y, X0z (X0 = X_j - X_i). Returns the force on i
    (x, y, z) [N] and the link energy [J]. Reads the table at l only (``blockwise``)."""
    ul = np.uint64(l)
    kn = table[ul, 0]
    ks = table[ul, 1]
    dn = d - table[ul, 2]
    n0x = table[ul, 3]
    n0y = table[ul, 4]
    n0z = table[ul, 5]
    ux = dx - table[ul, 6]
    uy = dy - table[ul, 7]
    uz = dz - table[ul, 8]
    un = ux * n0x + uy * n0y + uz * n0z
    wx = ux - un * n0x
    wy = uy - un * n0y
    wz = uz - un * n0z
    fn = kn * dn / d
    return (fn * dx + ks * wx, fn * dy + ks * wy, fn * dz + ks * wz,
            0.5 * (kn * dn * dn + ks * (wx * wx + wy * wy + wz * wz)))


def _check_3d(scene, name: str) -> None:
    if getattr(scene.shape, "space", "") != "3d":
        raise ModelError("link_law.model", f"link law {name!r} is for 3D lattices (fcc); "
                         "use 'elastic' or 'paper' in plane strain and axisymmetry",
                         value=name)


@attrs.frozen
class Paper3DLinks(Model):
    """Normal + tangential springs (the paper's links, elastic) on the 3D FCC lattice."""

    kind = "link_law"
    name = "paper-3d"
    stable_nu = (-1.0, 0.25)
    objective = False

    def needs_strain_recovery(self, space: str) -> bool:
        return False

    def min_intact_links(self, space: str) -> int:
        return 0  # pairwise: no strain fit to keep

    def validate(self, scene) -> None:
        _check_3d(scene, self.name)
        self.refuse_unstable_nu(scene, "uses pairwise tangential springs k_s = (1 - 4 nu)/"
                                "(1 + nu) k_n, negative for nu > 1/4 (docs/theory.md §11.2)")

    def setup(self, ctx: SetupContext) -> Setup:
        lat, mat = ctx.lattice, ctx.material
        E, nu = mat.youngs_modulus, mat.poisson_ratio
        X, links = lat.positions, lat.links
        D = X[links[:, 1]] - X[links[:, 0]]
        L0 = np.linalg.norm(D, axis=1)
        w = getattr(lat, "link_weight", None)
        w = np.ones(lat.n_links) if w is None else w
        kn = normal_stiffness(E, nu, 2.0 * lat.section_radius) * w
        # column-major, X0 = D per link (the loop's subtraction, once): blockwise, bit-identical
        table = np.asfortranarray(np.column_stack([kn, shear_ratio(nu) * kn, L0, D / L0[:, None],
                                                   D]))
        h = 2.0 * lat.section_radius / math.sqrt(2.0)
        c11, c12, c44 = cubic_constants(kn.max(), shear_ratio(nu) * kn.max(), h)
        derived = {"k_n (full link) [N/m]": float(kn.max()) if kn.size else 0.0,
                   "k_s/k_n": shear_ratio(nu),
                   "lattice C11, C12, C44 [Pa]": (c11, c12, c44),
                   "Zener anisotropy 2 C44/(C11 - C12)": 2 * c44 / (c11 - c12)}
        return Setup(arrays={"table": table},
                     kernels=[Kernel("link", spring3, ("self.table",), blockwise=True)],
                     derived=derived, state=())


def affine_link_forces(self, ctx: SetupContext, strain: np.ndarray) -> np.ndarray:
    """(n_links, 3) force of every link on its first element [N] under the small affine
    displacement u = strain . X of the reference lattice (the springs are linear): what the
    failure criterion's virial stress reads of a uniform strain, cell by cell (its surface
    correction, models/failure/virial3d.py)."""
    lat, mat = ctx.lattice, ctx.material
    E, nu = mat.youngs_modulus, mat.poisson_ratio
    X, links = lat.positions, lat.links
    D = X[links[:, 1]] - X[links[:, 0]]
    L0 = np.linalg.norm(D, axis=1)
    n = D / L0[:, None]
    w = getattr(lat, "link_weight", None)
    w = np.ones(lat.n_links) if w is None else w
    kn = normal_stiffness(E, nu, 2.0 * lat.section_radius) * w
    u = D @ np.asarray(strain, dtype=float).T
    un = np.einsum("la,la->l", u, n)
    return (kn * un)[:, None] * n + (shear_ratio(nu) * kn)[:, None] * (u - un[:, None] * n)


Paper3DLinks.affine_link_forces = affine_link_forces


def _no_2d_kit(cls):
    """The link-law kit runs on a 2D patch; paper-3d is checked in tests/test_3d_links.py."""
    return []


Paper3DLinks.conformance_examples = classmethod(_no_2d_kit)
MODELS = (Paper3DLinks,)
