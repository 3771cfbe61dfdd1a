"""Link law ``mls-stress`` ("Mode H", the default formulation; docs/theory.md §7).

The element stress comes from the recovered deformation gradient through the material (3D, hoop
stress included); nodal forces are energy consistent, f_j = -sum_i V0_i P_i . grad phi_j(X_i) plus
the hoop term -V0_i P_tt,i / r0_i on ring i. The lattice links only resist *non-affine* motion:
E_l = ½ alpha k_l (|x_ij| - |F_bar X_ij|)^2 with F_bar = ½(F_i + F_j), zero for any affine motion
(so
the moduli and the plastic flow are the continuum ones) and positive for the zero-energy (hourglass)
modes of nodal integration. Its exact gradient, including the part through F, is taken: the
derivative with respect to F_i is folded into the element's V0 P_i before the force scatter.
k_l is the eq. (1) series link stiffness evaluated with E -> 2 mu, nu -> 0, so the stabilisation
scales with the shear modulus and does not stiffen as nu -> 1/2.
"""

from __future__ import annotations

import math

import attrs
import numpy as np
from numba import njit, prange

from ...engine.schedule import pack_rows_schedule, unpack_rows_schedule
from ...errors import ModelError
from ...interfaces import Kernel, Model, PairPass, Setup, SetupContext
from ...params import in_range, param
from .elastic import link_stiffness
from .scatter import scatter_dEdF, scatter_row


@njit(inline="always")
def stabilisation_gather(i, j, F, dEdF, table):
    """F_i + F_j (in-plane block, row by row) for link (i, j): the pair values the law needs
    (``Kernel.gather``; unsigned indices: docs/performance.md, "The link loop in blocks")."""
    ui, uj = np.uint64(i), np.uint64(j)
    return (F[ui, 0, 0] + F[uj, 0, 0], F[ui, 0, 1] + F[uj, 0, 1],
            F[ui, 1, 0] + F[uj, 1, 0], F[ui, 1, 1] + F[uj, 1, 1])


@njit(inline="always")
def stabilisation_link(l, i, j, dx, dy, d, s00, s01, s10, s11, F, dEdF, table):
    """Non-affine stabilisation of link l: E_l = ½ k (|x_ij| - |F_bar X_ij|)^2 with
    F_bar = ½ (F_i + F_j) (s = F_i + F_j from ``stabilisation_gather``; the engine writes the
    loop). table: k_stab [N/m], X0x, X0y (X0 = X_j - X_i). Returns the force on i, the link
    energy [J] and dE_l/dF_bar / 2, which ``stabilisation_scatter`` adds into dEdF of both
    elements. Reads the table at l only: blockwise (docs/performance.md, "The link loop in three
    passes")."""
    ul = np.uint64(l)
    X0 = table[ul, 1]
    X1 = table[ul, 2]
    y0 = 0.5 * (s00 * X0 + s01 * X1)
    y1 = 0.5 * (s10 * X0 + s11 * X1)
    ly = math.sqrt(y0 * y0 + y1 * y1)
    fl = table[ul, 0] * (d - ly)
    h = -0.5 * fl / ly
    return (fl * dx / d, fl * dy / d, 0.5 * fl * (d - ly),
            h * y0 * X0, h * y0 * X1, h * y1 * X0, h * y1 * X1)


@njit(inline="always")
def stabilisation_scatter(i, j, h00, h01, h10, h11, F, dEdF, table):
    """dEdF_i += h and dEdF_j += h: the law's derivative through F_bar (``Kernel.scatter``)."""
    ui, uj = np.uint64(i), np.uint64(j)
    dEdF[ui, 0, 0] += h00
    dEdF[ui, 0, 1] += h01
    dEdF[ui, 1, 0] += h10
    dEdF[ui, 1, 1] += h11
    dEdF[uj, 0, 0] += h00
    dEdF[uj, 0, 1] += h01
    dEdF[uj, 1, 0] += h10
    dEdF[uj, 1, 1] += h11


# fastmath without nnan/ninf: NaN and Inf still reach the health check (7 % faster, measured)
FASTMATH = {"nsz", "arcp", "contract", "reassoc"}


@njit(fastmath=FASTMATH)
def _fold_in(X, f, P, volume, dEdF, axisym, r0, r1):
    """dEdF_i += V0_i P_i (in-plane block) and, in axisymmetry, the hoop term -V0_i P_tt,i / r0_i
    on f[i], for the elements r0 <= i < r1 (unsigned indices: docs/performance.md, "Unsigned
    indices")."""
    for i in range(np.uint64(r0), np.uint64(r1)):
        V = volume[i]
        for a in range(2):
            for b in range(2):
                dEdF[i, a, b] += V * P[i, a, b]
        if axisym:
            f[i, 0] -= V * P[i, 2, 2] / X[i, 0]


# Not cached on its own: it calls scatter_dEdF from another module (see engine/codegen.py).
@njit
def element_stress_forces(X, f, P, volume, ptr, idx, grad, sign, dEdF, params, rows):
    """Energy-consistent scatter of the element stresses (after the stabilisation links have
    added their part to dEdF): f_j -= sum_i V0_i P_i . grad phi_j(X_i), and the hoop term
    -V0_i P_tt,i / r0_i in axisymmetry (params[0] > 0). ``rows``: the packed row schedule of
    the operator (the parallel variant's). Returns 0: the stored energy is the material's."""
    _fold_in(X, f, P, volume, dEdF, params[0] > 0.0, 0, X.shape[0])
    scatter_dEdF(f, dEdF, ptr, idx, grad, sign)
    return 0.0


@njit(fastmath=FASTMATH, parallel=True)
def element_stress_forces_parallel(X, f, P, volume, ptr, idx, grad, sign, dEdF, params, rows):
    """``element_stress_forces`` for the parallel step module: the rows run in the race-free
    chunk colours of ``rows`` (engine/parallel_scatter.py), each chunk folding in its rows'
    stresses before scattering them (one parallel region per colour). Bit-identical for any
    thread count; equal to the serial kernel to round-off (the order between rows of different
    chunks, and of the hoop term among the additions into f[i], differ). Fusing the fold-in into
    each row's scatter was measured slower (1.2-2x at 1 thread: the hoop division then sits on
    the chain of additions into f)."""
    axisym = params[0] > 0.0
    start, order, cptr = unpack_rows_schedule(rows)
    for col in range(cptr.shape[0] - 1):
        for q in prange(cptr[col], cptr[col + 1]):
            c = order[q]
            _fold_in(X, f, P, volume, dEdF, axisym, start[c], start[c + 1])
            for i in range(start[c], start[c + 1]):
                scatter_row(f, dEdF, ptr, idx, grad, sign, i)
    return 0.0


@attrs.frozen
class MLSStress(Model):
    """Mode H: element stress from the recovered F, energy-consistent forces, stabilising links."""

    kind = "link_law"
    name = "mls-stress"
    needs_stress = True

    alpha: float = param(0.03, doc="stabilisation link stiffness / eq. (1) link stiffness at nu=0",
                         validator=in_range(0.0, 2.0))

    def needs_strain_recovery(self, space: str) -> bool:
        return True

    def validate(self, scene) -> None:
        if self.alpha == 0.0 and not scene.allow_unstable:
            raise ModelError("link_law.alpha", "alpha = 0 leaves the zero-energy (hourglass) "
                             "modes of nodal integration free (docs/theory.md §7); use alpha > 0 "
                             "or set allow_unstable = true", value=self.alpha)

    def setup(self, ctx: SetupContext) -> Setup:
        lat, mat = ctx.lattice, ctx.material
        k = self.alpha * link_stiffness(lat, 2.0 * mat.shear_modulus, 0.0)
        n = lat.n_elements
        X, links = lat.positions, lat.links
        X0 = X[links[:, 1]] - X[links[:, 0]]  # the loop's subtraction, once (bit-identical)
        arrays = {"table": np.asfortranarray(np.column_stack([k, X0])),
                  "dEdF": np.zeros((n, 2, 2)),
                  "params": np.array([1.0 if lat.axisymmetric else 0.0])}
        # no fastmath: blockwise, the loop is as fast without it (session 19), bit-identical to
        # the per-link loop, and exactly force-free at rest (fastmath's contractions rounded
        # d and |F_bar X0| differently: a body at rest drifted; docs/performance.md)
        kernels = [
            Kernel("link", stabilisation_link, ("F", "self.dEdF", "self.table"),
                   zero=("self.dEdF",), blockwise=True,
                   gather=PairPass(stabilisation_gather, 4),
                   scatter=PairPass(stabilisation_scatter, 4)),
            Kernel("internal", element_stress_forces,
                   ("X", "f", "P", "volume", "strain.ptr", "strain.idx", "strain.grad",
                    "strain.sign", "self.dEdF", "self.params", "strain.rows")),
        ]
        # the race-free row schedule of the operator (strain.*: one per body group; the engine
        # checks it, and renews it if needed, when the operator is rebuilt: _rebuild_strain)
        rows = pack_rows_schedule(ctx.arrays["strain.ptr"], ctx.arrays["strain.idx"])
        return Setup(arrays=arrays, kernels=kernels, state=(), shared={"strain.rows": rows},
                     derived={"stabilisation k (min/max) [N/m]": (float(k.min()), float(k.max()))})


MODELS = (MLSStress,)
