"""Quasi-static relaxation boundary: a prescribed velocity whose speed factor and a whole-body
damping are set between compiled chunks by a controller (engine/controller.py,
docs/theory.md §12).

``controlled-velocity`` is the ``velocity`` boundary (same face, components, velocity and
start-up ramp) with one more state array, ``control`` = [s0, s1, t0, t1, c, W_damp]:

- the prescribed velocity is ramp(t) x s(t) x value, with the speed factor s going from s0 at
  t0 to s1 at t1 along a half cosine (smooth: a velocity step of 1 m/s against alumina sends a
  40 MPa wave; the half cosine has no step in velocity and none in acceleration at its middle);
- a mass-proportional damping force f_i = -c m_i v_i on every element while c > 0 [1/s] (set
  only while the face is held, s = 0, so every motion it damps is non-affine); its work
  c m v^2 dt goes to the ``dissipated`` bucket and is also summed in W_damp [J] (the contact
  dashpot books into the same bucket).

The controller (``QuasiStaticController``) is made by :meth:`ControlledVelocity.controller`;
the engine asks every model of the step for one (``Simulation.controllers``). A scene with the
plain ``velocity`` boundary renders neither kernel and calls no controller.
"""

from __future__ import annotations

import math

import attrs
import numpy as np
from numba import njit, prange

from ..interfaces import Kernel, Setup, SetupContext
from ..params import non_negative, param, positive
from .boundaries import PrescribedVelocity, prescribe_velocity, ramp_factor
from .wall_candidates import CHUNKS

#: columns of the ``control`` array
S0, S1, T0, T1, DAMPING, DAMP_WORK = range(6)


@njit(cache=True)
def speed_factor(t, control):
    """s(t): s0 before t0, s1 after t1, a half cosine between (control columns above)."""
    t0 = control[2]
    t1 = control[3]
    if t <= t0:
        return control[0]
    if t >= t1:
        return control[1]
    u = (t - t0) / (t1 - t0)
    return control[0] + (control[1] - control[0]) * 0.5 * (1.0 - math.cos(math.pi * u))


@njit  # no cache=True: it calls boundaries.py's helpers (the step module's cache covers it)
def constrain_velocity_controlled(t, v, mass, elements, params, control):
    """``constrain_velocity`` with the prescribed value times the speed factor s(t); returns
    the constraint's work sum m (v_c - v_free) . v_c [J]."""
    s = ramp_factor(t, params[2 * v.shape[1]]) * speed_factor(t, control)
    return prescribe_velocity(v, mass, elements, params, s)


@njit(cache=True)  # once per chunk: compiled once, shared by both kernels
def _damp_chunk(c, v, f, mass, cm_per_kg):
    """f_i -= c m_i v_i over the elements of fixed chunk c; returns sum c m_i v_i^2 there."""
    n = v.shape[0]
    w = 0.0
    for i in range(c * n // CHUNKS, (c + 1) * n // CHUNKS):
        cm = cm_per_kg * mass[i]
        for k in range(v.shape[1]):
            f[i, k] -= cm * v[i, k]
            w += cm * v[i, k] * v[i, k]
    return w


@njit(cache=True)
def relaxation_damping(v, f, mass, control, dt):
    """f_i -= c m_i v_i for every element while c = control[4] > 0; returns the damping work
    over the step, c sum m v^2 dt [J] (v at the half step the forces are evaluated at), also
    added to control[5]. Summed over fixed chunks of the elements, in chunk order, as the
    parallel variant sums it."""
    c = control[4]
    if c <= 0.0:
        return 0.0
    w = 0.0
    for k in range(CHUNKS):
        w += _damp_chunk(k, v, f, mass, c)
    w *= dt
    control[5] += w
    return w


@njit(parallel=True)
def relaxation_damping_parallel(v, f, mass, control, dt):
    """:func:`relaxation_damping` with its chunks on the threads (the same bits)."""
    c = control[4]
    if c <= 0.0:
        return 0.0
    part = np.empty(CHUNKS)
    for k in prange(CHUNKS):
        part[k] = _damp_chunk(k, v, f, mass, c)
    w = 0.0
    for k in range(CHUNKS):
        w += part[k]
    w *= dt
    control[5] += w
    return w


@attrs.frozen
class ControlledVelocity(PrescribedVelocity):
    """Prescribed velocity with a speed factor and a hold-and-relax controller: after an
    isolated break (no further break for ``window`` s while the face keeps moving, undamped)
    the face is brought to rest over ``hold_ramp`` s, the body is damped (mass-proportional,
    ``damping`` [1/s]) until kinetic / elastic energy < ``ke_ratio`` (after at least
    ``min_hold`` s, at most ``max_hold`` s), then the face is brought back to speed over
    ``hold_ramp`` s. A break during the hold ends the damping at once (a cascade stays
    dynamic); once ``off_fraction`` of the links are broken or the elastic energy has fallen
    below (1 - ``off_drop``) of its maximum (the peak is past) the controller is off for the
    rest of the run (docs/theory.md §12)."""

    name = "controlled-velocity"

    window: float = param(1.5e-6, units="s", doc="look-ahead after a break: hold only if no "
                          "other break comes within it", validator=positive)
    hold_ramp: float = param(4e-6, units="s", doc="half-cosine ramp of the speed factor "
                             "1 -> 0 (hold) and 0 -> 1 (resume)", validator=positive)
    damping: float = param(3e6, units="1/s", doc="mass-proportional damping coefficient c "
                           "during the hold (f = -c m v)", validator=positive)
    ke_ratio: float = param(1e-4, units="1", doc="end the hold when kinetic / elastic energy "
                            "is below this", validator=positive)
    min_hold: float = param(2e-6, units="s", doc="shortest damped hold", validator=non_negative)
    max_hold: float = param(50e-6, units="s", doc="longest damped hold (then resume anyway)",
                            validator=positive)
    off_fraction: float = param(0.05, units="1", doc="controller off once this fraction of "
                                "the links is broken", validator=positive)
    off_drop: float = param(0.2, units="1", doc="controller off once the elastic energy has "
                            "fallen by this fraction of its maximum", validator=positive)

    def setup(self, ctx: SetupContext) -> Setup:
        """The ``velocity`` boundary's face and parameters, its constraint kernel replaced by the
        controlled one, plus the damping kernel and the ``control`` state array."""
        base = super().setup(ctx)
        control = np.array([1.0, 1.0, 0.0, 0.0, 0.0, 0.0])
        (constrain,) = base.kernels
        kernels = [Kernel("boundary", relaxation_damping,
                          ("v", "f", "mass", "self.control", "dt"), energy="dissipated"),
                   Kernel("constrain", constrain_velocity_controlled,
                          (*constrain.args, "self.control"), energy=constrain.energy)]
        return Setup(arrays={**base.arrays, "control": control},
                     kernels=kernels, state=("control",),
                     derived={"relaxation damping c [1/s]": self.damping,
                              "look-ahead window [s]": self.window})

    def controller(self, prefix: str):
        """The between-chunk controller of this boundary (arrays ``prefix.*``)."""
        from ..engine.controller import QuasiStaticController

        return QuasiStaticController(self, prefix)


MODELS = (ControlledVelocity,)
