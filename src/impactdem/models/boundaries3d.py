"""Boundary conditions of 3D bodies: symmetry plane, fixed face, prescribed velocity, rigid wall
(optionally with Coulomb friction), and the 3D body force ``gravity-3d``.

The 2D conditions (:mod:`impactdem.models.boundaries`) constrain two components; these take the
three of a 3D lattice (axis names x, y, z). ``symmetry-plane`` sets the normal velocity of the
elements on a symmetry face to zero and leaves them free to slide in the plane: with the FCC
lattice's half cells and half-weighted in-plane links on that face (lattices/fcc.py) the model
is the exact mirror half of the whole body in symmetric motion (docs/theory.md §11.4).
"""

from __future__ import annotations

import math

import attrs
import numpy as np
from numba import njit

from ..errors import SceneError
from ..interfaces import Kernel, Model, Setup, SetupContext
from ..params import finite, non_negative, param, positive
from . import wall_end_offset
from .boundaries import (  # dimension-generic: the FCC lattice's axes are named x, y, z
    _axis_index,
    _face_elements,
    _mask,
    constrain_velocity,
    wall_forces,
)
from .links.elastic import mindlin_ratio
from .wall_candidates import no_deformation, touching

AXES = ("x", "y", "z")


def _need_3d(ctx: SetupContext, key: str, name: str) -> None:
    if ctx.lattice.positions.shape[1] != 3:
        raise SceneError(f"{key}.model", "is a boundary condition of 3D bodies; use the 2D "
                         "conditions (fixed, velocity, rigid-wall) for plane strain and "
                         "axisymmetry", value=name)


def _velocity3(inst, attribute, value):
    from ..params import ParamError
    if not (isinstance(value, tuple) and len(value) == 3):
        raise ParamError(attribute.name, value, "must be 3 numbers (x, y, z)")


@njit
def _friction_pass3(elements, x, v, f, offset, stiffness, slip, energy, params, dt):
    axis = int(params[0])
    ta = 1 if axis == 0 else 0
    tb = 1 if axis == 2 else 2
    pos = params[1]
    sign = params[2]
    mu = params[4]
    kt_ratio = params[5]
    e = 0.0
    total = 0.0
    fric = 0.0
    for i in elements:
        pen = sign * (pos - x[i, axis]) + offset[i]
        if pen > 0.0:
            fn = stiffness[i] * pen
            f[i, axis] += sign * fn
            total += fn
            e += 0.5 * stiffness[i] * pen * pen
            kt = kt_ratio * stiffness[i]
            oa = slip[i, 0]
            ob = slip[i, 1]
            dua = v[i, ta] * dt
            dub = v[i, tb] * dt
            xa = oa + dua
            xb = ob + dub
            fa = -kt * xa
            fb = -kt * xb
            ft = math.sqrt(fa * fa + fb * fb)
            cap = mu * fn
            if ft > cap:
                scale = cap / ft
                fa *= scale
                fb *= scale
                xa *= scale
                xb *= scale
                fric += 0.5 * kt * (oa * oa + ob * ob - xa * xa - xb * xb
                                    + (oa + xa) * dua + (ob + xb) * dub)
            slip[i, 0] = xa
            slip[i, 1] = xb
            f[i, ta] += fa
            f[i, tb] += fb
            e += 0.5 * kt * (xa * xa + xb * xb)
        elif slip[i, 0] != 0.0 or slip[i, 1] != 0.0:  # lifted off: unloads by slip
            fric += 0.5 * kt_ratio * stiffness[i] * (slip[i, 0] * slip[i, 0]
                                                    + slip[i, 1] * slip[i, 1])
            slip[i, 0] = 0.0
            slip[i, 1] = 0.0
    params[3] = total
    energy[7] += fric
    return e


@njit(cache=True)
def wall_forces_friction3(x, v, f, offset, stiffness, slip, energy, params, dt):
    """3D penalty wall with Coulomb friction (docs/theory.md §11.8), the 3D counterpart of
    boundaries.wall_forces_friction: per element a 2-component incremental tangential spring
    (slip [m], along the two axes in the wall plane, in increasing axis order) of stiffness
    params[5] x the normal penalty, capped at mu f_n (params[4]). Friction dissipation to
    energy[7]: in a step that slips, the spring energy lost plus the trapezoidal work of the
    spring force on the motion; on lift-off, the energy the spring held. params[3] receives the
    total normal force [N]. Returns the normal and tangential spring energy [J]."""
    return _friction_pass3(range(x.shape[0]), x, v, f, offset, stiffness, slip, energy, params,
                           dt)


# Not cached on its own: compiled into the parallel step module (engine/codegen.py).
@njit
def wall_forces_friction3_parallel(x, v, f, offset, stiffness, slip, energy, params, dt):
    """:func:`wall_forces_friction3` over the elements near the wall or with a friction
    history, found on the threads (models/wall_candidates.py): bit-identical."""
    near = touching(x, offset, no_deformation(x), slip, int(params[0]), params[1], params[2])
    return _friction_pass3(near, x, v, f, offset, stiffness, slip, energy, params, dt)


@njit(cache=True)
def gravity_forces3(t, x, v, f, mass, g, energy, dt):
    """f_i += s(t) m_i g (g[0:3] [m/s^2]) with s ramping linearly from 0 to 1 over g[3] [s];
    returns the potential -s sum m_i g . x_i [J]; while the ramp grows, the change of the
    potential at fixed x is work done on the body (energy[3]), as models/body_forces.py."""
    ramp = g[3]
    s = 1.0 if ramp <= 0.0 else min(1.0, t / ramp)
    e = 0.0
    for i in range(x.shape[0]):
        f[i, 0] += s * mass[i] * g[0]
        f[i, 1] += s * mass[i] * g[1]
        f[i, 2] += s * mass[i] * g[2]
        e -= mass[i] * (g[0] * x[i, 0] + g[1] * x[i, 1] + g[2] * x[i, 2])
    if ramp > 0.0 and t < ramp:
        energy[3] += e * dt / ramp
    return s * e


@attrs.frozen
class Gravity3D(Model):
    """Uniform gravitational acceleration on every element of a 3D body."""

    kind = "body_force"
    name = "gravity-3d"

    acceleration: tuple[float, float, float] = param((0.0, 0.0, -9.81), units="m/s^2",
                                                     doc="gravitational acceleration (x, y, z)",
                                                     validator=_velocity3)
    ramp_time: float = param(0.0, units="s", doc="linear ramp from zero; 0: at once",
                             validator=non_negative)

    def setup(self, ctx: SetupContext) -> Setup:
        _need_3d(ctx, ctx.key, self.name)
        g = np.array([*self.acceleration, self.ramp_time], dtype=float)
        if not np.all(np.isfinite(g[:3])):
            raise SceneError(f"{ctx.key}.acceleration", "must be finite [m/s^2]",
                             value=list(self.acceleration))
        kernel = Kernel("boundary", gravity_forces3,
                        ("t", "x", "v", "f", "mass", "self.g", "energy", "dt"),
                        energy="boundary_potential")
        return Setup(arrays={"g": g}, kernels=[kernel], state=(),
                     derived={"|g| [m/s^2]": float(np.linalg.norm(g[:3]))})


@attrs.frozen
class PrescribedVelocity3D(Model):
    """Elements of a face of a 3D body move with a prescribed velocity (optionally ramped)."""

    kind = "boundary"
    name = "velocity-3d"

    face: str = param(doc="lattice face: xmin ... zmax, bottom, top, symmetry-x/-y/-z")
    velocity: tuple[float, float, float] = param((0.0, 0.0, 0.0), units="m/s",
                                                 doc="prescribed velocity (x, y, z)",
                                                 validator=_velocity3)
    components: tuple[str, ...] = param(("all",), doc="constrained components: x, y, z or all")
    ramp_time: float = param(0.0, units="s", doc="linear ramp from rest; 0 = immediate",
                             validator=non_negative)

    def setup(self, ctx: SetupContext) -> Setup:
        _need_3d(ctx, ctx.key, self.name)
        elements = _face_elements(ctx, self.face, ctx.key)
        params = np.array(list(_mask(ctx, self.components, ctx.key)) + list(self.velocity)
                          + [self.ramp_time], dtype=float)
        kernel = Kernel("constrain", constrain_velocity,
                        ("t", "v", "mass", "self.elements", "self.params"),
                        energy="boundary_work")
        return Setup(arrays={"elements": elements, "params": params}, kernels=[kernel],
                     state=())


@attrs.frozen
class FixedFace3D(PrescribedVelocity3D):
    """Elements of a face of a 3D body do not move (in the constrained components)."""

    name = "fixed-3d"

    velocity: tuple[float, float, float] = attrs.field(
        default=(0.0, 0.0, 0.0), init=False, metadata={"units": "m/s", "doc": "always zero"})
    ramp_time: float = attrs.field(default=0.0, init=False, metadata={"units": "s",
                                                                        "doc": "n/a"})


@attrs.frozen
class SymmetryPlane(Model):
    """Mirror symmetry: the elements of a face lying in a plane normal to ``axis`` keep zero
    velocity along ``axis`` and slide freely in the plane."""

    kind = "boundary"
    name = "symmetry-plane"

    axis: str = param(doc="normal of the symmetry plane: x, y or z", choices=AXES)
    face: str = param("", doc="face on the plane; default symmetry-<axis> (the shape's cut), "
                      "else e.g. xmin of a box")

    def setup(self, ctx: SetupContext) -> Setup:
        _need_3d(ctx, ctx.key, self.name)
        a = _axis_index(ctx, self.axis, ctx.key)
        elements = _face_elements(ctx, self.face or f"symmetry-{self.axis}", ctx.key)
        coord = ctx.lattice.positions[elements, a]
        spread = float(np.ptp(coord)) if coord.size else 0.0
        if spread > 1e-9 * ctx.lattice.section_radius:
            raise SceneError(f"{ctx.key}.face", f"is not a plane normal to {self.axis} (its "
                             f"elements span {spread:.3g} m along {self.axis})",
                             value=self.face or f"symmetry-{self.axis}")
        mask = [0.0, 0.0, 0.0]
        mask[a] = 1.0
        params = np.array(mask + [0.0, 0.0, 0.0, 0.0])
        kernel = Kernel("constrain", constrain_velocity,
                        ("t", "v", "mass", "self.elements", "self.params"),
                        energy="boundary_work")
        return Setup(arrays={"elements": elements, "params": params}, kernels=[kernel],
                     state=(), derived={"elements on the plane": int(elements.size),
                                        "plane position [m]": float(coord[0])
                                        if coord.size else float("nan")})


@attrs.frozen
class RigidWall3D(Model):
    """Fixed rigid plane normal to ``axis`` (penalty contact, optional Coulomb friction) for 3D
    bodies.

    An element touches the wall when its end face reaches it: the centre minus its offset c to
    the body's planar face along ``axis`` (h for a full cell, 0 on the face), the offset carried
    by the element's recovered F (c F_aa, ``end_offset = "deformed"``, models/wall_end_offset.py:
    the wall row can shorten axially as the material does) or rigid (``"reference"``). The
    penalty stiffness is ``stiffness_factor`` x 2 k_n of the element's 3D normal link (the wall
    is the other half of a link, docs/theory.md §11.2) x the number of face links per face
    element (4 on a {100} face), halved for each plane normal to the wall that halves the cell
    (on a symmetry plane: the quarter of a bar is then the exact quarter at the wall).
    With ``friction`` > 0 each element in contact carries a 2-component tangential spring of
    ``tangential_ratio`` x its penalty, capped at mu f_n (docs/theory.md §11.8); the end offset
    is then the reference one."""

    kind = "boundary"
    name = "rigid-wall-3d"

    axis: str = param("z", doc="axis the wall is normal to", choices=AXES)
    position: float = param(0.0, units="m", doc="coordinate of the wall plane", validator=finite)
    side: str = param("below", doc="side of the plane the wall occupies",
                      choices=("below", "above"))
    stiffness_factor: float = param(1.0, doc="penalty stiffness / 4 x 2 k_n", validator=positive)
    end_offset: str = param("deformed", doc="centre-to-end-face distance: deformed (c F_aa, "
                            "carried by the recovered F; needs a 3D strain recovery and no "
                            "friction, else reference) or reference (rigid c)",
                            choices=("deformed", "reference"))
    friction: float = param(0.0, doc="Coulomb friction coefficient mu against the wall",
                            validator=non_negative)
    tangential_ratio: float | None = param(None, doc="tangential / normal penalty; default "
                                           "Mindlin's 2(1 - nu)/(2 - nu)")

    def setup(self, ctx: SetupContext) -> Setup:
        from .links.paper3d import normal_stiffness

        _need_3d(ctx, ctx.key, self.name)
        lat, mat = ctx.lattice, ctx.material
        a = _axis_index(ctx, self.axis, ctx.key)
        kn = normal_stiffness(mat.youngs_modulus, mat.poisson_ratio, 2.0 * lat.section_radius)
        stiffness = np.full(lat.n_elements, self.stiffness_factor * 4.0 * 2.0 * kn)
        offsets = getattr(lat, "surface_offsets", None)
        offset = offsets[:, a].copy() if offsets is not None else \
            np.full(lat.n_elements, lat.section_radius)
        if offsets is not None:  # a cell halved by a plane normal to the wall (a symmetry
            # plane, a box side) has half the footprint on the wall: half the stiffness, so a
            # quarter model is the exact mirror quarter of the whole body at the wall too
            for b in range(3):
                if b != a:
                    stiffness[offsets[:, b] == 0.0] *= 0.5
        kt = self.tangential_ratio if self.tangential_ratio is not None else \
            mindlin_ratio(mat.poisson_ratio)
        # axis, position, side, total normal force [N] (written by the kernel); with friction
        # also mu and the tangential ratio
        params = np.array([a, self.position, 1.0 if self.side == "below" else -1.0, 0.0]
                          + ([self.friction, kt] if self.friction > 0.0 else []))
        arr = ctx.arrays
        arrays = {"offset": offset, "stiffness": stiffness, "params": params}
        if self.friction > 0.0:  # only a scene with wall friction pays for it
            arrays["slip"] = np.zeros((lat.n_elements, 2))
            kernel = Kernel("boundary", wall_forces_friction3,
                            ("x", "v", "f", "self.offset", "self.stiffness", "self.slip",
                             "energy", "self.params", "dt"), energy="boundary_potential")
            omega2 = float(np.max(stiffness / arr["mass"])) * (1.0 + kt)
        elif self.end_offset == "deformed" and "F" in arr and "strain.sign3" in arr:
            kernel = Kernel("boundary", wall_end_offset.wall_forces_deformed3,
                            ("x", "f", "F", "self.offset", "self.stiffness", "strain.ptr",
                             "strain.idx", "strain.grad", "strain.sign3", "self.params"),
                            energy="boundary_potential")
            omega2 = wall_end_offset.omega2_bound3(offset, stiffness, arr["mass"],
                                                   arr["strain.ptr"], arr["strain.idx"],
                                                   arr["strain.grad"], arr["strain.sign3"], a)
        else:
            kernel = Kernel("boundary", wall_forces,
                            ("x", "f", "self.offset", "self.stiffness", "self.params"),
                            energy="boundary_potential")
            omega2 = float(np.max(stiffness / arr["mass"]))
        return Setup(arrays=arrays, kernels=[kernel], omega2_bound=omega2,
                     state=("slip",) if self.friction > 0.0 else (),
                     derived={"wall penalty stiffness [N/m]": float(stiffness[0]),
                              "tangential / normal penalty": kt})


MODELS = (SymmetryPlane, FixedFace3D, PrescribedVelocity3D, RigidWall3D, Gravity3D)
