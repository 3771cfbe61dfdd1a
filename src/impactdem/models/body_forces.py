"""Body forces (kind ``body_force``, ``[[body_force]]`` in a scene): gravity."""

from __future__ import annotations

import math

import attrs
import numpy as np
from numba import njit

from ..errors import SceneError
from ..interfaces import Kernel, Model, Setup, SetupContext
from ..params import non_negative, param


@njit(cache=True)
def gravity_forces(t, x, v, f, mass, g, energy, dt):
    """f_i += s(t) m_i g with s ramping linearly from 0 to 1 over g[2] [s] (g[2] = 0: at once);
    returns the potential energy -s sum m_i g . x_i [J] (zero at the origin). While the ramp
    grows, the potential changes at fixed x: that part is work done on the body by whoever
    turns gravity on, booked in ``boundary_work`` (energy[3])."""
    ramp = g[2]
    s = 1.0 if ramp <= 0.0 else min(1.0, t / ramp)
    e = 0.0
    for i in range(x.shape[0]):
        f[i, 0] += s * mass[i] * g[0]
        f[i, 1] += s * mass[i] * g[1]
        e -= mass[i] * (g[0] * x[i, 0] + g[1] * x[i, 1])
    if ramp > 0.0 and t < ramp:
        energy[3] += e * dt / ramp  # d(potential)/ds ds at fixed x
    return s * e


@attrs.frozen
class Gravity(Model):
    """Uniform gravitational acceleration on every element."""

    kind = "body_force"
    name = "gravity"

    acceleration: tuple[float, float] = param((0.0, -9.81), units="m/s^2",
                                              doc="gravitational acceleration (axis 0, axis 1)")
    ramp_time: float = param(0.0, units="s", doc="linear ramp from zero (settles a body under "
                             "gravity without a drop); 0: at once", validator=non_negative)

    def setup(self, ctx: SetupContext) -> Setup:
        g = np.array([*self.acceleration, self.ramp_time], dtype=float)
        if not np.all(np.isfinite(g[:2])):
            raise SceneError(f"{ctx.key}.acceleration", "must be finite [m/s^2]",
                             value=list(self.acceleration))
        if ctx.lattice.axisymmetric and g[0] != 0.0:
            raise SceneError(f"{ctx.key}.acceleration", "in axisymmetry gravity can only act "
                             "along the axis (component 0 is radial)", value=list(g))
        kernel = Kernel("boundary", gravity_forces,
                        ("t", "x", "v", "f", "mass", "self.g", "energy", "dt"),
                        energy="boundary_potential")
        return Setup(arrays={"g": g}, kernels=[kernel], state=(),
                     derived={"|g| [m/s^2]": float(math.hypot(*g[:2]))})


MODELS = (Gravity,)
