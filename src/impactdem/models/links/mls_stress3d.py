"""Link law ``mls-stress-3d``: Mode H in 3D (docs/theory.md §11.5), elastic.

The element stress comes from the recovered deformation gradient F (strain recovery
``least-squares-3d``) through a compressible neo-Hookean energy

    W(F) = mu/2 (tr F^T F - 3) - mu ln J + lambda/2 (ln J)^2,
    P = mu (F - F^-T) + lambda ln J F^-T,

whose linearisation at F = I is isotropic linear elasticity with (lambda, mu) for any nu < 1/2;
it is objective and resists inversion (W -> inf as J -> 0). Nodal forces are energy consistent,
f = -dU/dx with U = sum_i V0_i W(F_i). The links resist only non-affine motion,
E_l = ½ alpha k_l (|x_ij| - |F_bar X_ij|)^2, F_bar = ½(F_i + F_j), with its exact gradient (the
part through F folded into dU/dF_i before the scatter); k_l = w_l mu L / sqrt(2), the 3D normal
link stiffness of §11.2 with E -> 2 mu, nu -> 0 (it scales with mu and does not stiffen as
nu -> 1/2), w_l the lattice's link weight. With material ``j2-linear-hardening`` the stress is
the Hencky J2 update of :mod:`impactdem.models.plasticity3d` instead (the 2D materials' stress
kernels assume the in-plane block form of F).
"""

from __future__ import annotations

import math

import attrs
import numpy as np
from numba import njit

from ...errors import ModelError
from ...interfaces import Kernel, Model, Setup, SetupContext
from ...params import in_range, param
from ..plasticity import INF_YIELD
from ..plasticity3d import initial_state, j2_hencky_stress3

#: Materials with a 3D stress update here.
MATERIALS = ("elastic", "j2-linear-hardening")


@njit(cache=True)
def neo_hookean_stress(F, volume, flag, P, sigma, params):
    """P_i = mu (F - F^-T) + lambda ln J F^-T and the Cauchy stress sigma_i = P_i F_i^T / J_i
    (n, 6: xx, yy, zz, xy, yz, xz) for every element with a strain fit (flag < 2; others
    P = sigma = 0); returns the stored energy sum V0_i W(F_i) [J]. params: lambda, mu [Pa]."""
    lam = params[0]
    mu = params[1]
    e = 0.0
    for i in range(F.shape[0]):
        if flag[i] >= 2:
            for a in range(3):
                for b in range(3):
                    P[i, a, b] = 0.0
            for a in range(6):
                sigma[i, a] = 0.0
            continue
        a00, a01, a02 = F[i, 0, 0], F[i, 0, 1], F[i, 0, 2]
        a10, a11, a12 = F[i, 1, 0], F[i, 1, 1], F[i, 1, 2]
        a20, a21, a22 = F[i, 2, 0], F[i, 2, 1], F[i, 2, 2]
        c00 = a11 * a22 - a12 * a21
        c01 = a12 * a20 - a10 * a22
        c02 = a10 * a21 - a11 * a20
        c10 = a02 * a21 - a01 * a22
        c11 = a00 * a22 - a02 * a20
        c12 = a01 * a20 - a00 * a21
        c20 = a01 * a12 - a02 * a11
        c21 = a02 * a10 - a00 * a12
        c22 = a00 * a11 - a01 * a10
        J = a00 * c00 + a01 * c01 + a02 * c02
        if J <= 0.0:
            J = 1e-300  # inverted: the energy is infinite; the health check stops the run
        lnJ = math.log(J)
        s = (lam * lnJ - mu) / J  # (lambda ln J - mu) F^-T, F^-T = cofactor / J
        P[i, 0, 0] = mu * a00 + s * c00
        P[i, 0, 1] = mu * a01 + s * c01
        P[i, 0, 2] = mu * a02 + s * c02
        P[i, 1, 0] = mu * a10 + s * c10
        P[i, 1, 1] = mu * a11 + s * c11
        P[i, 1, 2] = mu * a12 + s * c12
        P[i, 2, 0] = mu * a20 + s * c20
        P[i, 2, 1] = mu * a21 + s * c21
        P[i, 2, 2] = mu * a22 + s * c22
        # sigma = P F^T / J = (mu (b - I) + lambda ln J I) / J, b = F F^T (cof F^T = J I)
        inv_j = 1.0 / J
        d = lam * lnJ - mu
        sigma[i, 0] = (mu * (a00 * a00 + a01 * a01 + a02 * a02) + d) * inv_j
        sigma[i, 1] = (mu * (a10 * a10 + a11 * a11 + a12 * a12) + d) * inv_j
        sigma[i, 2] = (mu * (a20 * a20 + a21 * a21 + a22 * a22) + d) * inv_j
        sigma[i, 3] = mu * (a00 * a10 + a01 * a11 + a02 * a12) * inv_j
        sigma[i, 4] = mu * (a10 * a20 + a11 * a21 + a12 * a22) * inv_j
        sigma[i, 5] = mu * (a00 * a20 + a01 * a21 + a02 * a22) * inv_j
        i1 = (a00 * a00 + a01 * a01 + a02 * a02 + a10 * a10 + a11 * a11 + a12 * a12
              + a20 * a20 + a21 * a21 + a22 * a22)
        e += volume[i] * (0.5 * mu * (i1 - 3.0) - mu * lnJ + 0.5 * lam * lnJ * lnJ)
    return e


@njit(inline="always")
def stabilisation_link3(l, i, j, dx, dy, dz, d, X, F, dEdF, table):
    """Non-affine stabilisation of link l, E_l = ½ k (|x_ij| - |F_bar X_ij|)^2 (the engine writes
    the loop); its derivative through F_bar goes into dEdF of both ends. table: k [N/m].
    Returns the force on i and the link energy [J]."""
    X0 = X[j, 0] - X[i, 0]
    X1 = X[j, 1] - X[i, 1]
    X2 = X[j, 2] - X[i, 2]
    y0 = 0.5 * ((F[i, 0, 0] + F[j, 0, 0]) * X0 + (F[i, 0, 1] + F[j, 0, 1]) * X1
                + (F[i, 0, 2] + F[j, 0, 2]) * X2)
    y1 = 0.5 * ((F[i, 1, 0] + F[j, 1, 0]) * X0 + (F[i, 1, 1] + F[j, 1, 1]) * X1
                + (F[i, 1, 2] + F[j, 1, 2]) * X2)
    y2 = 0.5 * ((F[i, 2, 0] + F[j, 2, 0]) * X0 + (F[i, 2, 1] + F[j, 2, 1]) * X1
                + (F[i, 2, 2] + F[j, 2, 2]) * X2)
    ly = math.sqrt(y0 * y0 + y1 * y1 + y2 * y2)
    fl = table[l, 0] * (d - ly)
    h = -0.5 * fl / ly
    for a in range(3):
        ya = h * (y0 if a == 0 else (y1 if a == 1 else y2))
        dEdF[i, a, 0] += ya * X0
        dEdF[i, a, 1] += ya * X1
        dEdF[i, a, 2] += ya * X2
        dEdF[j, a, 0] += ya * X0
        dEdF[j, a, 1] += ya * X1
        dEdF[j, a, 2] += ya * X2
    return fl * dx / d, fl * dy / d, fl * dz / d, 0.5 * fl * (d - ly)


@njit(cache=True)
def element_stress_forces3(f, volume, P, ptr, idx, grad, sign, dEdF):
    """T_i = dEdF_i (stabilisation) + V0_i P_i, scattered through the operator:
    f_j -= s_k T_i g_k (s_k the reflection of a mirror ghost entry), f_i += sum_k T_i g_k.
    Returns 0 (energies are booked by the stress and link kernels)."""
    for i in range(f.shape[0]):
        V = volume[i]
        t = np.empty((3, 3))
        for a in range(3):
            for b in range(3):
                t[a, b] = dEdF[i, a, b] + V * P[i, a, b]
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            g0 = grad[k, 0]
            g1 = grad[k, 1]
            g2 = grad[k, 2]
            q0 = t[0, 0] * g0 + t[0, 1] * g1 + t[0, 2] * g2
            q1 = t[1, 0] * g0 + t[1, 1] * g1 + t[1, 2] * g2
            q2 = t[2, 0] * g0 + t[2, 1] * g1 + t[2, 2] * g2
            f[j, 0] -= sign[k, 0] * q0
            f[j, 1] -= sign[k, 1] * q1
            f[j, 2] -= sign[k, 2] * q2
            s0 += q0
            s1 += q1
            s2 += q2
        f[i, 0] += s0
        f[i, 1] += s1
        f[i, 2] += s2
    return 0.0


@attrs.frozen
class MLSStress3D(Model):
    """Mode H in 3D: neo-Hookean element stress from the recovered F, energy-consistent forces,
    non-affine stabilisation links (elastic)."""

    kind = "link_law"
    name = "mls-stress-3d"
    #: The engine does not run the material's (2D) stress update: this law computes the element
    #: stress itself (like ``mls-stress`` it carries the stress in the elements, so failure
    #: criteria must read ``stress_array`` instead of a virial stress of the links).
    needs_stress = False
    #: It carries the stress in the elements (the 2D ``mls-stress`` says so with needs_stress).
    stress_based = True
    #: Full array name of the element Cauchy stress [Pa], (n, 6): xx, yy, zz, xy, yz, xz,
    #: written in phase ``stress`` for every element with a strain fit (0 without one).
    stress_array = "link_law.sigma"

    alpha: float = param(0.03, doc="stabilisation link stiffness / 3D normal link stiffness "
                         "at E = 2 mu, nu = 0", validator=in_range(0.0, 2.0))

    def needs_strain_recovery(self, space: str) -> bool:
        return True

    def min_intact_links(self, space: str) -> int:
        return 6

    def validate(self, scene) -> None:
        if getattr(scene.shape, "space", "") != "3d":
            raise ModelError("link_law.model", "mls-stress-3d is for 3D lattices (fcc); use "
                             "'mls-stress' in plane strain and axisymmetry", value=self.name)
        strain = scene.strain_recovery
        if strain is None or strain.name != "least-squares-3d":
            raise ModelError("strain_recovery.model", "mls-stress-3d needs the 3D strain "
                             "recovery: set [strain_recovery] model = \"least-squares-3d\"",
                             value=None if strain is None else strain.name)
        if scene.material.name not in MATERIALS:
            raise ModelError("material.model", "mls-stress-3d has its own 3D stress updates "
                             "(neo-Hookean elastic, Hencky J2 with linear hardening); other "
                             "materials have no 3D update yet", value=scene.material.name,
                             allowed=MATERIALS)
        if self.alpha == 0.0 and not scene.allow_unstable:
            raise ModelError("link_law.alpha", "alpha = 0 leaves the zero-energy modes of nodal "
                             "integration free; use alpha > 0 or set allow_unstable = true",
                             value=self.alpha)

    def setup(self, ctx: SetupContext) -> Setup:
        lat, mat = ctx.lattice, ctx.material
        mu, lam = mat.shear_modulus, mat.lame_lambda
        w = getattr(lat, "link_weight", None)
        w = np.ones(lat.n_links) if w is None else w
        L = 2.0 * lat.section_radius
        k = self.alpha * mu * L / math.sqrt(2.0) * w
        n = lat.n_elements
        arrays = {"table": k[:, None].copy(), "dEdF": np.zeros((n, 3, 3)),
                  "P": np.zeros((n, 3, 3)), "sigma": np.zeros((n, 6)),
                  "params": np.array([lam, mu])}
        y0, H = mat.yield_parameters()
        outputs = {"stress": ("self.sigma", None, "Pa", "Cauchy stress (xx, yy, zz, xy, yz, xz)")}
        state = ()
        if y0 < INF_YIELD:  # Hencky J2 (plasticity3d.py)
            arrays.update(params=np.array([lam + 2.0 * mu / 3.0, mu, y0, H]),
                          state=initial_state(n))
            stress = Kernel("stress", j2_hencky_stress3,
                            ("F", "volume", "strain.flag", "self.P", "self.sigma",
                             "self.state", "energy", "self.params"))
            outputs["plastic_strain"] = ("self.state", 9, "1", "equivalent plastic strain")
            state = ("state",)
        else:
            stress = Kernel("stress", neo_hookean_stress,
                            ("F", "volume", "strain.flag", "self.P", "self.sigma",
                             "self.params"))
        kernels = [
            stress,
            Kernel("link", stabilisation_link3, ("X", "F", "self.dEdF", "self.table"),
                   zero=("self.dEdF",)),
            Kernel("internal", element_stress_forces3,
                   ("f", "volume", "self.P", "strain.ptr", "strain.idx", "strain.grad",
                    "strain.sign3", "self.dEdF")),
        ]
        return Setup(arrays=arrays, kernels=kernels, state=state, outputs=outputs,
                     derived={"stabilisation k (full link) [N/m]": float(k.max())
                              if k.size else 0.0})


def _no_2d_kit(cls):
    """The link-law kit runs on a 2D patch; mls-stress-3d is checked in
    tests/test_3d_stress.py."""
    return []


MLSStress3D.conformance_examples = classmethod(_no_2d_kit)
MODELS = (MLSStress3D,)
