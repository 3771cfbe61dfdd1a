"""A local plugin file, written as a third party would: link law ``damped-elastic``.

The eq. (1) elastic links of impactdem plus a linear viscous dashpot in parallel with every normal
spring, f = c (v_j - v_i) . n n with c = 2 zeta sqrt(k_n m_i m_j / (m_i + m_j)), zeta the damping
ratio of the link's two-body oscillator. The dissipated power times dt goes to the ``dissipated``
energy bucket, so the energy balance stays closed.
"""

import math

import attrs
import numpy as np
from numba import njit

from impactdem.hookspecs import hookimpl
from impactdem.interfaces import Kernel
from impactdem.models.links.elastic import ElasticLinks
from impactdem.params import non_negative, param


@njit(cache=True)
def dashpot_forces(x, v, f, links, c, dt):
    """Normal dashpots; returns the energy dissipated over one step, P dt [J]."""
    p = 0.0
    for l in range(links.shape[0]):
        i = links[l, 0]
        j = links[l, 1]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        d = math.sqrt(dx * dx + dy * dy)
        nx = dx / d
        ny = dy / d
        dvn = (v[j, 0] - v[i, 0]) * nx + (v[j, 1] - v[i, 1]) * ny
        fn = c[l] * dvn
        f[i, 0] += fn * nx
        f[i, 1] += fn * ny
        f[j, 0] -= fn * nx
        f[j, 1] -= fn * ny
        p += fn * dvn
    return p * dt


@attrs.frozen
class DampedElasticLinks(ElasticLinks):
    """Elastic links with a linear viscous dashpot on the normal relative velocity."""

    name = "damped-elastic"

    damping_ratio: float = param(0.05, doc="zeta of the two-body link oscillator",
                                 validator=non_negative)

    def setup(self, ctx):
        setup = super().setup(ctx)
        links, m = ctx.lattice.links, ctx.arrays["mass"]
        kn = setup.arrays["table"][:, 0]
        mi, mj = m[links[:, 0]], m[links[:, 1]]
        setup.arrays["c"] = 2.0 * self.damping_ratio * np.sqrt(kn * mi * mj / (mi + mj))
        setup.kernels.append(Kernel("internal", dashpot_forces,
                                    ("x", "v", "f", "links", "self.c", "dt"), energy="dissipated"))
        return setup


@hookimpl
def impactdem_register(registry):
    registry.add(DampedElasticLinks)
