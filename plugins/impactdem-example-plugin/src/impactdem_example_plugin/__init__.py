"""impactdem plugin: link law ``central`` (pairwise central forces, no shear springs).

A central-force hexagonal lattice has lambda = mu (Cauchy relation), i.e. nu = 1/4 in plane strain.
The normal stiffness is eq. (1) evaluated at nu = 1/4, so the lattice's Young's modulus is the
material's E; the material's Poisson's ratio is not used. Plane strain only (rings would need
the hoop energy as well).
"""

from __future__ import annotations

import attrs
import numpy as np
from numba import njit

from impactdem.errors import ModelError
from impactdem.hookspecs import hookimpl
from impactdem.interfaces import Kernel, Model, Setup
from impactdem.models.links.elastic import link_stiffness

__version__ = "0.2.0"


@njit(inline="always")
def central_link(l, i, j, dx, dy, d, table):
    """Normal spring of link l on the objective stretch |x_j - x_i| - L0 (impactdem writes the
    loop around this body, with the intact-link mask in failure scenes); table columns: k_n,
    L0. Returns the force on element i and the link energy [J]."""
    dn = d - table[l, 1]
    fn = table[l, 0] * dn / d
    return fn * dx, fn * dy, 0.5 * table[l, 0] * dn * dn


@attrs.frozen
class CentralLinks(Model):
    """Central-force links (k_s = 0): Cauchy solid, nu = 1/4 in plane strain, E as given."""

    kind = "link_law"
    name = "central"

    def validate(self, scene) -> None:
        if scene.space != "plane-strain":
            raise ModelError("link_law.model", "link law 'central' is plane-strain only",
                             value=self.name)

    def setup(self, ctx) -> Setup:
        lat = ctx.lattice
        X, links = lat.positions, lat.links
        L0 = np.linalg.norm(X[links[:, 1]] - X[links[:, 0]], axis=1)
        kn = link_stiffness(lat, ctx.material.youngs_modulus, 0.25)
        # the body reads its table at l only and writes nothing: blockwise (vectorised passes)
        kernel = Kernel("link", central_link, ("self.table",), blockwise=True)
        return Setup(arrays={"table": np.column_stack([kn, L0])}, kernels=[kernel],
                     derived={"k_n (link, max) [N/m]": float(kn.max())})


@hookimpl
def impactdem_register(registry):
    registry.add(CentralLinks)
