"""Link law ``mls-shear`` ("Mode Z", paper-consistent; docs/theory.md §2.4).

Eq. (1) normal links (series half-links) on the Green-Lagrange stretch (d^2 - L0^2)/(2 L0),
with the tangential link deformation taken from the recovered strain instead of the relative
displacement (Zhao's MLS lattice-spring idea): u_s = L0 s0 . E_bar . n0 with
E_bar = ½(E_i + E_j) Green-Lagrange, so rigid rotation costs nothing and k_s = (1 - 4 nu) k_n < 0
is harmless in the bulk. Energy consistent: dE/dF is scattered through the recovery operator.
In axisymmetry the hoop energy V [(lambda/2 + mu) e_t^2 + lambda e_t tr2(e)] is added in
Green-Lagrange strains.

Plasticity (when the material yields): element-level J2 on the Green-Lagrange strain (radial
return with linear hardening, additive E = E_e + E_p) gives a plastic strain E_p per element;
links and hoop see only the elastic part (bond plastic stretch L0 n0.E_p.n0, bond plastic shear
L0 s0.E_p.n0), all in the same objective measure. Elastic: stable up to nu ~ 0.45 (free
patches). Plastic: stable in axisymmetric impact up to moderate strain (80 m/s Taylor bar), but
at 227 m/s the additive split in Green-Lagrange strain is not isochoric at finite strain and the
bar collapses (docs/theory.md §2.4), hence refused in axisymmetric plasticity.
"""

from __future__ import annotations

import math

import attrs
import numpy as np
from numba import njit

from ...engine.parallel_scatter import scatter_dEdF_scheduled
from ...engine.schedule import pack_rows_schedule
from ...errors import ModelError
from ...interfaces import Kernel, Model, Setup, SetupContext
from ..plasticity import INF_YIELD
from .elastic import link_stiffness
from .hoop import add_hoop_green_lagrange, add_hoop_green_lagrange_parallel
from .scatter import scatter_dEdF


@njit(cache=True)
def _element_plasticity(F, ep, mparams, volume, energy):
    """Radial return on the Green-Lagrange strain minus e_p (the measure the links and the hoop
    term use, objective under finite rotation); ep (n, 5): e_p 00, 11, 01, 22 and eps_p."""
    mu = mparams[1]
    y0 = mparams[2]
    H = mparams[3]
    if y0 >= 1e299:
        return 0.0
    wp = 0.0
    for i in range(F.shape[0]):
        f00 = F[i, 0, 0]
        f01 = F[i, 0, 1]
        f10 = F[i, 1, 0]
        f11 = F[i, 1, 1]
        e00 = 0.5 * (f00 * f00 + f10 * f10 - 1.0) - ep[i, 0]
        e11 = 0.5 * (f01 * f01 + f11 * f11 - 1.0) - ep[i, 1]
        e01 = 0.5 * (f00 * f01 + f10 * f11) - ep[i, 2]
        e22 = 0.5 * (F[i, 2, 2] ** 2 - 1.0) - ep[i, 3]
        mean = (e00 + e11 + e22) / 3.0
        d00 = e00 - mean
        d11 = e11 - mean
        d22 = e22 - mean
        nrm = math.sqrt(d00 * d00 + d11 * d11 + d22 * d22 + 2.0 * e01 * e01)
        q = 2.0 * mu * math.sqrt(1.5) * nrm
        yld = y0 + H * ep[i, 4]
        if q > yld:
            dg = (q - yld) / (3.0 * mu + H)
            c = 1.5 * dg * 2.0 * mu / q
            ep[i, 0] += c * d00
            ep[i, 1] += c * d11
            ep[i, 2] += c * e01
            ep[i, 3] += c * d22
            ep[i, 4] += dg
            wp += volume[i] * dg * (yld + 0.5 * H * dg)
    energy[4] += wp
    return 0.0


@njit(cache=True)
def _project(F, q, sx, sy, nx, ny):
    """(F s, F n) of element q's in-plane deformation gradient, as (Fs_0, Fs_1, Fn_0, Fn_1)."""
    return (F[q, 0, 0] * sx + F[q, 0, 1] * sy, F[q, 1, 0] * sx + F[q, 1, 1] * sy,
            F[q, 0, 0] * nx + F[q, 0, 1] * ny, F[q, 1, 0] * nx + F[q, 1, 1] * ny)


@njit(inline="always")
def mls_shear_link(l, i, j, dx, dy, d, F, dEdF, table, ep):
    """Normal link on the Green-Lagrange stretch + MLS-strain shear link l (the engine writes the
    loop); table: k_n, k_s, L0, n0x, n0y. dE/dF of the shear part goes into dEdF. Returns the
    force on i and the link energy [J]."""
    kn = table[l, 0]
    ks = table[l, 1]
    L0 = table[l, 2]
    nx = table[l, 3]
    ny = table[l, 4]
    sx = -ny
    sy = nx
    pe00 = 0.5 * (ep[i, 0] + ep[j, 0])
    pe11 = 0.5 * (ep[i, 1] + ep[j, 1])
    pe01 = 0.5 * (ep[i, 2] + ep[j, 2])
    # normal link deformation in the same (Green-Lagrange) measure: (d^2 - L0^2) / (2 L0)
    # = L0 n0.E.n0 for any affine motion
    dn = (d * d - L0 * L0) / (2.0 * L0)
    dn -= L0 * (nx * nx * pe00 + 2.0 * nx * ny * pe01 + ny * ny * pe11)
    fn = kn * dn / L0
    # shear from the Green-Lagrange strain: s.E.n = ½ (F s).(F n) per element
    ai = _project(F, i, sx, sy, nx, ny)
    aj = _project(F, j, sx, sy, nx, ny)
    us = 0.25 * L0 * (ai[0] * ai[2] + ai[1] * ai[3] + aj[0] * aj[2] + aj[1] * aj[3])
    us -= L0 * (sx * nx * pe00 + (sx * ny + sy * nx) * pe01 + sy * ny * pe11)
    fs = ks * us
    h = 0.25 * L0 * fs
    for q, pq in ((i, ai), (j, aj)):
        fs0, fs1, fn0, fn1 = pq
        dEdF[q, 0, 0] += h * (fn0 * sx + fs0 * nx)
        dEdF[q, 0, 1] += h * (fn0 * sy + fs0 * ny)
        dEdF[q, 1, 0] += h * (fn1 * sx + fs1 * nx)
        dEdF[q, 1, 1] += h * (fn1 * sy + fs1 * ny)
    return fn * dx, fn * dy, 0.5 * (kn * dn * dn + ks * us * us)


@njit  # calls helpers from other modules: not cached on its own (see codegen)
def mls_shear_elements(x, X, f, volume, F, ptr, idx, grad, sign, dEdF, ep, params, rows):
    """After the links: the hoop energy (axisymmetry, params[0] > 0; params[1:3] lambda, mu [Pa])
    in Green-Lagrange strains, then the scatter of dE/dF through the recovery operator.
    ``rows``: the packed row schedule of the operator (the parallel variant's)."""
    e = 0.0
    if params[0] > 0.0:
        e = add_hoop_green_lagrange(x, X, f, volume, F, dEdF, params[1], params[2], ep)
    scatter_dEdF(f, dEdF, ptr, idx, grad, sign)
    return e


@njit
def mls_shear_elements_parallel(x, X, f, volume, F, ptr, idx, grad, sign, dEdF, ep, params,
                                rows):
    """:func:`mls_shear_elements` for the parallel step module: the hoop terms
    element-parallel, the scatter in the race-free row colours of ``rows``
    (engine/parallel_scatter.py). Forces bit-identical for any thread count, equal to the
    serial kernel's to round-off."""
    e = 0.0
    if params[0] > 0.0:
        e = add_hoop_green_lagrange_parallel(x, X, f, volume, F, dEdF, params[1], params[2], ep)
    scatter_dEdF_scheduled(f, dEdF, ptr, idx, grad, sign, rows)
    return e


@attrs.frozen
class MLSShear(Model):
    """Mode Z: eq. (1) normal links, shear link deformation from the recovered strain."""

    kind = "link_law"
    name = "mls-shear"
    stable_nu = (-1.0, 0.45)

    def needs_strain_recovery(self, space: str) -> bool:
        return True

    def validate(self, scene) -> None:
        self.refuse_unstable_nu(scene, "has negative stiffness modes on free surfaces above "
                                "nu = 0.45 (docs/theory.md §2.4)")
        yields = getattr(scene.material, "yield_parameters", lambda: (INF_YIELD, 0.0))()[0]
        if yields < INF_YIELD and scene.space == "axisymmetric" and not scene.allow_unstable:
            raise ModelError("link_law.model", "plastic 'mls-shear' is unstable in axisymmetry in "
                             "our tests (docs/theory.md §2.4); use 'mls-stress', or set "
                             "allow_unstable = true", value=self.name)

    def setup(self, ctx: SetupContext) -> Setup:
        lat, mat = ctx.lattice, ctx.material
        E, nu = mat.youngs_modulus, mat.poisson_ratio
        X, links = lat.positions, lat.links
        d = X[links[:, 1]] - X[links[:, 0]]
        L0 = np.linalg.norm(d, axis=1)
        kn = link_stiffness(lat, E, nu)
        table = np.column_stack([kn, (1.0 - 4.0 * nu) * kn, L0, d[:, 0] / L0, d[:, 1] / L0])
        y0, H = mat.yield_parameters() if hasattr(mat, "yield_parameters") else (INF_YIELD, 0.0)
        n = lat.n_elements
        arrays = {"table": table, "dEdF": np.zeros((n, 2, 2)), "ep": np.zeros((n, 5)),
                  "material": np.array([mat.bulk_modulus, mat.shear_modulus, y0, H]),
                  "params": np.array([1.0 if lat.axisymmetric else 0.0, mat.lame_lambda,
                                      mat.shear_modulus])}
        kernels = [
            Kernel("stress", _element_plasticity,
                   ("F", "self.ep", "self.material", "volume", "energy")),
            Kernel("link", mls_shear_link, ("F", "self.dEdF", "self.table", "self.ep"),
                   zero=("self.dEdF",)),
            Kernel("internal", mls_shear_elements,
                   ("x", "X", "f", "volume", "F", "strain.ptr", "strain.idx", "strain.grad",
                    "strain.sign", "self.dEdF", "self.ep", "self.params", "strain.rows")),
        ]
        # the race-free row schedule of the operator, as mls-stress shares it
        rows = pack_rows_schedule(ctx.arrays["strain.ptr"], ctx.arrays["strain.idx"])
        outputs = {"plastic_strain": ("self.ep", 4, "1", "equivalent plastic strain")} \
            if y0 < INF_YIELD else {}
        return Setup(arrays=arrays, kernels=kernels, outputs=outputs, state=("ep",),
                     shared={"strain.rows": rows},
                     derived={"k_n (link, min/max) [N/m]": (float(kn.min()), float(kn.max())),
                              "k_s/k_n": 1.0 - 4.0 * nu})


MODELS = (MLSShear,)
