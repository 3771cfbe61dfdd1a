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
nu -> 1/2), w_l the lattice's link weight.

The element stress is the material's 3D stress update, ``material.stress_setup_3d(ctx)``
(contracts/material.py; the 2D ``stress_setup`` kernels assume the in-plane block form of F):
the built-ins' (neo-Hookean above, Hencky J2 for ``j2-linear-hardening``,
:mod:`impactdem.models.materials3d`) and a plugin's go through the same path. Its arrays are
booked as this law's (``link_law.mat_<name>``) and its ``P`` and ``sigma`` are this law's
``link_law.P`` and ``link_law.sigma``; a material without the method is refused by name.
"""

from __future__ import annotations

import math

import attrs
import numpy as np
from numba import njit, prange

from ...engine.schedule import pack_rows_schedule, unpack_rows_schedule
from ...errors import ModelError
from ...interfaces import Kernel, Model, Setup, SetupContext
from ...params import in_range, param
from ..materials3d import neo_hookean_stress

__all__ = ["MLSStress3D", "neo_hookean_stress", "material_stress_3d"]

#: Built-in materials with a 3D stress update (Material.stress_setup_3d, models/materials3d.py).
MATERIALS = ("elastic", "j2-linear-hardening")
#: The 3D material contract's method (contracts/material.py).
METHOD = "stress_setup_3d"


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


@njit(inline="always")
def _stress_row3(i, f, volume, P, ptr, idx, grad, sign, dEdF, t):
    """Row i of the scatter (t: a 3x3 scratch)."""
    V = volume[i]
    for a in range(3):
        for b in range(3):
            t[a, b] = dEdF[i, a, b] + V * P[i, a, b]
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    for k in range(np.uint64(ptr[i]), np.uint64(ptr[i + 1])):
        j = np.uint64(idx[k])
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


@njit(cache=True)
def element_stress_forces3(f, volume, P, ptr, idx, grad, sign, dEdF, rows):
    """T_i = dEdF_i (stabilisation) + V0_i P_i, scattered through the operator:
    f_j -= s_k T_i g_k (s_k the reflection of a mirror ghost entry), f_i += sum_k T_i g_k.
    Returns 0 (energies are booked by the stress and link kernels). One 3x3 scratch for all
    elements, unsigned stencil indices (docs/performance.md, "Unsigned indices"). ``rows``: the
    packed row schedule of the operator (the parallel variant's)."""
    t = np.empty((3, 3))
    for i in range(f.shape[0]):
        _stress_row3(i, f, volume, P, ptr, idx, grad, sign, dEdF, t)
    return 0.0


# Not cached on its own: compiled into the parallel step module (engine/codegen.py).
@njit(parallel=True)
def element_stress_forces3_parallel(f, volume, P, ptr, idx, grad, sign, dEdF, rows):
    """:func:`element_stress_forces3` for the parallel step module: the rows in the race-free
    chunk colours of ``rows`` (engine/schedule.py). Bit-identical for any thread count, equal
    to the serial kernel to round-off (the order between rows of different chunks differs)."""
    start, order, cptr = unpack_rows_schedule(rows)
    for col in range(cptr.shape[0] - 1):
        for q in prange(cptr[col], cptr[col + 1]):
            c = order[q]
            t = np.empty((3, 3))
            for i in range(start[c], start[c + 1]):
                _stress_row3(i, f, volume, P, ptr, idx, grad, sign, dEdF, t)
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
        if not callable(getattr(scene.material, METHOD, None)):
            raise ModelError("material.model", f"mls-stress-3d takes the element stress from "
                             f"the material's 3D update, and material "
                             f"{scene.material.name!r} has no method {METHOD}(ctx) "
                             f"(contracts/material.py)", value=scene.material.name)
        if self.alpha == 0.0 and not scene.allow_unstable:
            raise ModelError("link_law.alpha", "alpha = 0 leaves the zero-energy modes of nodal "
                             "integration free; use alpha > 0 or set allow_unstable = true",
                             value=self.alpha)

    def setup(self, ctx: SetupContext) -> Setup:
        lat, mat = ctx.lattice, ctx.material
        mu = mat.shear_modulus
        w = getattr(lat, "link_weight", None)
        w = np.ones(lat.n_links) if w is None else w
        L = 2.0 * lat.section_radius
        k = self.alpha * mu * L / math.sqrt(2.0) * w
        n = lat.n_elements
        arrays = {"table": k[:, None].copy(), "dEdF": np.zeros((n, 3, 3))}
        stress, mat_arrays, state, outputs, derived = material_stress_3d(mat, ctx)
        arrays.update(mat_arrays)
        kernels = [
            *stress,
            Kernel("link", stabilisation_link3, ("X", "F", "self.dEdF", "self.table"),
                   zero=("self.dEdF",)),
            Kernel("internal", element_stress_forces3,
                   ("f", "volume", "self.P", "strain.ptr", "strain.idx", "strain.grad",
                    "strain.sign3", "self.dEdF", "strain.rows")),
        ]
        derived["stabilisation k (full link) [N/m]"] = float(k.max()) if k.size else 0.0
        # the race-free row schedule of the operator, as mls-stress shares it
        rows = pack_rows_schedule(ctx.arrays["strain.ptr"], ctx.arrays["strain.idx"])
        return Setup(arrays=arrays, kernels=kernels, state=state, outputs=outputs,
                     derived=derived, shared={"strain.rows": rows})


def material_stress_3d(material, ctx: SetupContext):
    """The material's 3D stress update booked as this law's: (kernels, arrays, state names,
    outputs, derived). The material's own array ``a`` becomes ``mat_a``, its shared ``P`` and
    ``sigma`` this law's ``P`` and ``sigma`` (so ``link_law.sigma`` is the element Cauchy
    stress, ``stress_array``)."""
    ms = getattr(material, METHOD)(ctx)
    n = ctx.lattice.n_elements
    for name, shape in (("P", (n, 3, 3)), ("sigma", (n, 6))):
        got = ms.shared.get(name)
        if got is None or got.shape != shape:
            raise ModelError("material.model", f"{material.name!r}: {METHOD}() must share "
                             f"{name!r} of shape {shape}", value=material.name)
    arrays = {"P": ms.shared["P"], "sigma": ms.shared["sigma"]}
    arrays.update({f"mat_{k}": v for k, v in ms.arrays.items()})

    def rename(a: str) -> str:
        if a in ("P", "sigma"):
            return f"self.{a}"
        return f"self.mat_{a[5:]}" if a.startswith("self.") else a

    kernels = [attrs.evolve(kk, args=tuple(rename(a) for a in kk.args),
                            zero=tuple(rename(z) for z in kk.zero)) for kk in ms.kernels]
    own = ms.arrays if ms.state is None else ms.state
    state = tuple(f"mat_{k}" for k in own)
    outputs = {"stress": ("self.sigma", None, "Pa", "Cauchy stress (xx, yy, zz, xy, yz, xz)")}
    outputs.update({k: (rename(v[0]), *v[1:]) for k, v in ms.outputs.items()})
    derived = {f"material: {k}": v for k, v in ms.derived.items()}
    return kernels, arrays, state, outputs, derived


def _no_2d_kit(cls):
    """The link-law kit runs on a 2D patch; mls-stress-3d is checked in
    tests/test_3d_stress.py."""
    return []


MLSStress3D.conformance_examples = classmethod(_no_2d_kit)
MODELS = (MLSStress3D,)
