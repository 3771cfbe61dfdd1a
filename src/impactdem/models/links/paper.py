"""Link law ``paper``: the paper's links as printed, eq. (1)-(3) (docs/theory.md §2).

Eq. (1) half-link springs in series (as link law ``elastic``), each link a spring plus a plastic
link with the von Mises criterion in link-force space and loading/unloading per eq. (3)
(:mod:`.link_plasticity`). The tangential deformation is the relative displacement (not
objective) and the yield criterion omits the hoop stress, as in the paper. Stable only for
nu <= 1/4 with free surfaces; kept for regression against the paper.
"""

from __future__ import annotations

import attrs
import numpy as np
from numba import njit

from ...errors import ModelError
from ...interfaces import Kernel, Setup, SetupContext
from ...params import param
from .elastic import ElasticLinks
from .link_plasticity import return_map


def plastic_link_parameters(nu: float) -> tuple[float, float]:
    """lambda_n, lambda_s of eq. (1)."""
    lam_n = 1.0 / (3.0 * (1.0 - 2.0 * nu))
    lam_s = (5.0 - 24.0 * nu + 24.0 * nu * nu) / (3.0 * (1.0 - 6.0 * nu + 8.0 * nu * nu))
    return lam_n, lam_s


@njit(inline="always")
def plastic_link(l, i, j, dx, dy, d, X, table, state, params, energy):
    """Paper link l with plasticity (the engine writes the loop). table: the elastic table
    (k_n, k_s, L0, s0x, s0y, X0x, X0y), V_l; state: u_n^p, u_s^p, eps_l; params: lambda_n,
    lambda_s, sigma_0, H, G, variant factor.
    Adds the plastic work to energy[4]; returns the force on i and the elastic link energy."""
    kn = table[l, 0]
    ks = table[l, 1]
    un = d - table[l, 2]
    us = ((dx - (X[j, 0] - X[i, 0])) * table[l, 3] + (dy - (X[j, 1] - X[i, 1])) * table[l, 4])
    Vl = table[l, 7]
    sy = params[2] + params[3] * state[l, 2]
    cap = params[5] * Vl * sy * sy / (18.0 * params[4])
    fn_tr = kn * (un - state[l, 0])
    fs_tr = ks * (us - state[l, 1])
    fn, fs, g = return_map(fn_tr, fs_tr, kn, ks, params[0], params[1], cap)
    if g > 0.0:
        dun = (fn_tr - fn) / kn
        dus = (fs_tr - fs) / ks
        state[l, 0] += dun
        state[l, 1] += dus
        dw = fn * dun + fs * dus
        energy[4] += dw
        state[l, 2] += 3.0 * dw / (Vl * sy)
    return (fn * dx / d + fs * table[l, 3], fn * dy / d + fs * table[l, 4],
            0.5 * (fn * fn / kn + fs * fs / ks))


@attrs.frozen
class PaperLinks(ElasticLinks):
    """The paper's links as printed: eq. (1) springs + plastic links, von Mises in force space."""

    name = "paper"

    yield_threshold: str = param("consistent", doc="consistent: k in eq. (2) is the series link "
                                 "stiffness (yield at sigma_y in a uniform state); printed: eq. "
                                 "(1) half-link k (yields at sqrt(2) sigma_y)",
                                 choices=("consistent", "printed"))

    def validate(self, scene) -> None:
        super().validate(scene)
        yields = getattr(scene.material, "yield_parameters", lambda: (1e300, 0.0))()[0] < 1e300
        if yields and scene.space == "axisymmetric" and not scene.allow_unstable:
            raise ModelError(
                "link_law.model", "plastic links in axisymmetry are unstable: a yielded link has "
                "no hydrostatic resistance, and the elastic hoop coupling then drives an unbounded "
                "collapse (docs/theory.md §2.3); use 'mls-stress', or set allow_unstable = true",
                value=self.name)

    def setup(self, ctx: SetupContext) -> Setup:
        base = super().setup(ctx)
        mat = ctx.material
        y0, H = mat.yield_parameters() if hasattr(mat, "yield_parameters") else (1e300, 0.0)
        if y0 >= 1e300:
            return base
        lat = ctx.lattice
        vol = lat.volume
        Vl = 0.5 * (vol[lat.links[:, 0]] + vol[lat.links[:, 1]])
        table = np.column_stack([base.arrays["table"], Vl])
        lam_n, lam_s = plastic_link_parameters(mat.poisson_ratio)
        fac = 1.0 if self.yield_threshold == "consistent" else 2.0
        params = np.array([lam_n, lam_s, y0, H, mat.shear_modulus, fac])
        kernels = [Kernel("link", plastic_link, ("X", "self.table", "self.state", "self.plastic",
                                                 "energy"))]
        kernels += [k for k in base.kernels if k.function is not base.kernels[0].function]
        arrays = dict(base.arrays, table=table, state=np.zeros((lat.n_links, 3)), plastic=params)
        base.derived["lambda_n, lambda_s"] = (lam_n, lam_s)
        cap = fac * Vl * y0 * y0 / (18.0 * mat.shear_modulus)
        fy = np.sqrt(2.0 * cap * table[:, 0] / lam_n)
        base.derived["normal link force at yield, pure stretch (min/max) [N]"] = (
            float(fy.min()), float(fy.max()))
        return Setup(arrays=arrays, kernels=kernels, derived=base.derived, state=("state",),
                     shared=base.shared)


MODELS = (PaperLinks,)
