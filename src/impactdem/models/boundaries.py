"""Boundary conditions: rigid planar wall (penalty, optional Coulomb friction), fixed face,
prescribed velocity, affine grip (faces moved with a homogeneous deformation rate)."""

from __future__ import annotations

import math

import attrs
import numpy as np
from numba import njit

from ..errors import SceneError
from ..interfaces import Kernel, Model, Setup, SetupContext
from ..params import finite, non_negative, param, positive
from . import wall_end_offset
from .links.elastic import half_link_stiffness, mindlin_ratio
from .wall_candidates import no_deformation, no_history, touching


def _face_elements(ctx: SetupContext, face: str, key: str) -> np.ndarray:
    faces = ctx.lattice.faces
    if face not in faces:
        raise SceneError(f"{key}.face", "unknown face of this lattice", value=face,
                         allowed=sorted(faces))
    return faces[face].astype(np.int64)


def _axis_index(ctx: SetupContext, axis: str, key: str) -> int:
    names = ctx.lattice.axis_names
    if axis not in names:
        raise SceneError(f"{key}.axis", "unknown axis", value=axis, allowed=names)
    return names.index(axis)


@njit
def _wall_pass(elements, x, f, offset, stiffness, params):
    axis = int(params[0])
    pos = params[1]
    sign = params[2]
    e = 0.0
    total = 0.0
    for i in elements:
        pen = sign * (pos - x[i, axis]) + offset[i]
        if pen > 0.0:
            fi = stiffness[i] * pen
            f[i, axis] += sign * fi
            total += fi
            e += 0.5 * stiffness[i] * pen * pen
    params[3] = total
    return e


@njit(cache=True)
def wall_forces(x, f, offset, stiffness, params):
    """Penalty f = k (gap deficit) along the wall normal; params: axis, position, normal sign."""
    return _wall_pass(range(x.shape[0]), x, f, offset, stiffness, params)


# Not cached on its own: compiled into the parallel step module (engine/codegen.py).
@njit
def wall_forces_parallel(x, f, offset, stiffness, params):
    """:func:`wall_forces` over the elements near the wall, found on the threads
    (models/wall_candidates.py): bit-identical."""
    near = touching(x, offset, no_deformation(x), no_history(), int(params[0]), params[1],
                    params[2])
    return _wall_pass(near, x, f, offset, stiffness, params)


@njit
def _friction_pass(elements, x, v, f, offset, stiffness, slip, energy, params, dt):
    axis = int(params[0])
    tang = 1 - axis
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
            old = slip[i]
            du = v[i, tang] * dt
            xi = old + du
            ft = -kt * xi
            cap = mu * fn
            if abs(ft) > cap:
                ft = cap if ft > 0.0 else -cap
                xi = -ft / kt
                # the spring energy lost plus the trapezoidal work on the motion (as in the
                # contact law, models/contact/kernels.py): cap x slip when sliding steadily
                fric += 0.5 * kt * (old * old - xi * xi + (old + xi) * du)
            slip[i] = xi
            f[i, tang] += ft
            e += 0.5 * kt * xi * xi
        elif slip[i] != 0.0:  # lifted off: the spring unloads by slip as f_n -> 0
            fric += 0.5 * kt_ratio * stiffness[i] * slip[i] * slip[i]
            slip[i] = 0.0
    params[3] = total
    energy[7] += fric
    return e


@njit(cache=True)
def wall_forces_friction(x, v, f, offset, stiffness, slip, energy, params, dt):
    """Penalty wall with Coulomb friction: an incremental tangential spring per element (slip,
    the elastic tangential displacement [m]) of stiffness params[5] x the normal penalty, capped
    at mu f_n (params[4]); friction dissipation goes to energy[7] (in a step that slips, the
    spring energy lost plus the trapezoidal work on the motion; on lift-off, the energy the
    spring held). Returns the normal and tangential spring energy [J]."""
    return _friction_pass(range(x.shape[0]), x, v, f, offset, stiffness, slip, energy, params,
                          dt)


# Not cached on its own: compiled into the parallel step module (engine/codegen.py).
@njit
def wall_forces_friction_parallel(x, v, f, offset, stiffness, slip, energy, params, dt):
    """:func:`wall_forces_friction` over the elements near the wall or with a friction history,
    found on the threads (models/wall_candidates.py): bit-identical."""
    near = touching(x, offset, no_deformation(x), slip.reshape(slip.shape[0], 1), int(params[0]),
                    params[1], params[2])
    return _friction_pass(near, x, v, f, offset, stiffness, slip, energy, params, dt)


@attrs.frozen
class RigidWall(Model):
    """Fixed rigid planar wall normal to ``axis``; penalty contact, optional Coulomb friction.

    An element touches the wall when its surface (centre minus its offset to the body's end face,
    R for a full cell) reaches the wall. The penalty stiffness is ``stiffness_factor`` times the
    element's eq. (1) half-link stiffness: the wall acts like the other half of a link.
    """

    kind = "boundary"
    name = "rigid-wall"

    axis: str = param("z", doc="axis the wall is normal to (r/z or x/y)")
    position: float = param(0.0, units="m", doc="coordinate of the wall plane", validator=finite)
    side: str = param("below", doc="side of the plane the wall occupies",
                      choices=("below", "above"))
    stiffness_factor: float = param(1.0, doc="penalty stiffness / element half-link stiffness "
                                    "(larger: less compliance, smaller stable step)",
                                    validator=positive)
    friction: float = param(0.0, doc="Coulomb friction coefficient mu against the wall",
                            validator=non_negative)
    tangential_ratio: float | None = param(None, doc="tangential / normal penalty; default "
                                           "Mindlin's 2(1 - nu)/(2 - nu)")
    end_offset: str = param("deformed", doc="centre-to-end-face distance: deformed (c F_nn, "
                            "carried by the recovered F; models/wall_end_offset.py) or reference "
                            "(rigid c); deformed needs a strain recovery and no friction, else "
                            "reference", choices=("deformed", "reference"))

    def setup(self, ctx: SetupContext) -> Setup:
        key = ctx.key
        lat, mat = ctx.lattice, ctx.material
        axis = _axis_index(ctx, self.axis, key)
        R = lat.radii()  # per element: bodies may have their own R and material
        area = 2.0 * math.sqrt(3.0) * R * R
        kappa = half_link_stiffness(mat.youngs_modulus, mat.poisson_ratio, area, R)
        measure = 2.0 * math.pi * lat.positions[:, 0] if lat.axisymmetric else lat.thickness
        # an element on a face carries the face area of half a hexagon side per cell
        stiffness = self.stiffness_factor * kappa * measure
        offset = lat.surface_offset if axis == 1 else R.copy()
        sign = 1.0 if self.side == "below" else -1.0
        kt = self.tangential_ratio if self.tangential_ratio is not None else \
            mindlin_ratio(mat.poisson_ratio)
        params = np.array([axis, self.position, sign, 0.0, self.friction, kt])
        arrays = {"offset": offset.astype(float), "stiffness": stiffness, "params": params}
        omega2 = float(np.max(stiffness / (ctx.arrays["mass"])))
        deformed = (self.end_offset == "deformed" and self.friction == 0.0
                    and "F" in ctx.arrays and "strain.ptr" in ctx.arrays)
        if deformed:
            a = ctx.arrays
            omega2 = wall_end_offset.omega2_bound(offset, stiffness, a["mass"], a["strain.ptr"],
                                                  a["strain.idx"], a["strain.grad"], axis)
            kernel = Kernel("boundary", wall_end_offset.wall_forces_deformed,
                            ("x", "f", "F", "self.offset", "self.stiffness", "strain.ptr",
                             "strain.idx", "strain.grad", "strain.sign", "self.params"),
                            energy="boundary_potential")
        elif self.friction > 0.0:  # only a scene with wall friction pays for it
            arrays["slip"] = np.zeros(lat.n_elements)
            kernel = Kernel("boundary", wall_forces_friction,
                            ("x", "v", "f", "self.offset", "self.stiffness", "self.slip",
                             "energy", "self.params", "dt"), energy="boundary_potential")
            omega2 *= 1.0 + kt
        else:
            kernel = Kernel("boundary", wall_forces,
                            ("x", "f", "self.offset", "self.stiffness", "self.params"),
                            energy="boundary_potential")
        derived = {"wall penalty stiffness (max) [N/m]": float(stiffness.max()),
                   "end offset": "deformed (c F_nn)" if deformed else "reference (rigid c)"}
        if self.end_offset == "deformed" and not deformed:
            derived["end offset"] += (": friction > 0" if self.friction > 0.0 else
                                      ": no strain recovery over the whole scene (one per body "
                                      "when bodies have their own models)")
        return Setup(arrays=arrays, kernels=[kernel], omega2_bound=omega2,
                     state=("slip",) if self.friction > 0.0 else (), derived=derived)


@njit(cache=True)
def constrain_velocity(t, v, mass, elements, params):
    """Set v[e, c] = ramp(t) * value_c for constrained components; return the constraint's work.

    params (d = v.shape[1], 2 or 3): d masks, d values [m/s], ramp_time [s]. Work = sum m
    (v_c - v_free) . v_c (the reaction impulse times the prescribed velocity).
    """
    return prescribe_velocity(v, mass, elements, params, ramp_factor(t, params[2 * v.shape[1]]))


@njit(cache=True)
def ramp_factor(t, ramp_time):
    """The start-up ramp factor min(1, t / ramp_time) (1 without a ramp)."""
    return 1.0 if ramp_time <= 0.0 else min(1.0, t / ramp_time)


@njit(cache=True)
def prescribe_velocity(v, mass, elements, params, s):
    """v[e, c] = s * value_c for the constrained components; returns the constraint's work
    sum m (v_c - v_free) . v_c [J]."""
    d = v.shape[1]
    w = 0.0
    for k in range(elements.shape[0]):
        i = elements[k]
        for c in range(d):
            if params[c] > 0.0:
                vc = s * params[d + c]
                w += mass[i] * (vc - v[i, c]) * vc
                v[i, c] = vc
    return w


def _mask(ctx, components, key) -> tuple[float, ...]:
    """1.0 for every constrained component of the lattice's axes (2 or 3), else 0.0."""
    names = ctx.lattice.axis_names
    if "all" in components:
        return tuple(1.0 for _ in names)
    for c in components:
        if c not in names:
            raise SceneError(f"{key}.components", "unknown component", value=c,
                             allowed=(*names, "all"))
    return tuple(1.0 if n in components else 0.0 for n in names)


@attrs.frozen
class PrescribedVelocity(Model):
    """Elements of a face move with a prescribed velocity (optionally ramped up from zero)."""

    kind = "boundary"
    name = "velocity"

    face: str = param(doc="lattice face: bottom, top, axis/left, outer/right")
    velocity: tuple[float, float] = param((0.0, 0.0), units="m/s",
                                          doc="prescribed velocity (axis 0, axis 1)")
    components: tuple[str, ...] = param(("all",), doc="constrained components: names or 'all'")
    ramp_time: float = param(0.0, units="s", doc="linear ramp from rest; 0 = immediate",
                             validator=non_negative)

    def _values(self):
        return self.velocity

    def setup(self, ctx: SetupContext) -> Setup:
        key = ctx.key
        elements = _face_elements(ctx, self.face, key)
        m0, m1 = _mask(ctx, self.components, key)
        v0, v1 = self._values()
        params = np.array([m0, m1, v0, v1, self.ramp_time])
        kernel = Kernel("constrain", constrain_velocity,
                        ("t", "v", "mass", "self.elements", "self.params"), energy="boundary_work")
        return Setup(arrays={"elements": elements, "params": params}, kernels=[kernel])


@attrs.frozen
class FixedFace(PrescribedVelocity):
    """Elements of a face do not move (in the constrained components)."""

    name = "fixed"

    velocity: tuple[float, float] = attrs.field(default=(0.0, 0.0), init=False,
                                                metadata={"units": "m/s", "doc": "always zero"})
    ramp_time: float = attrs.field(default=0.0, init=False, metadata={"units": "s", "doc": "n/a"})
@njit(cache=True)
def constrain_affine(t, v, X, mass, elements, params):
    """Set v[e, c] = ramp(t) * rate_c * (X[e, c] - origin_c) for constrained components; return
    the constraint's work (as constrain_velocity). params (d = v.shape[1]): d masks, d rates
    [1/s], d origin coordinates [m], ramp_time [s]."""
    d = v.shape[1]
    s = ramp_factor(t, params[3 * d])
    w = 0.0
    for k in range(elements.shape[0]):
        i = elements[k]
        for c in range(d):
            if params[c] > 0.0:
                vc = s * params[d + c] * (X[i, c] - params[2 * d + c])
                w += mass[i] * (vc - v[i, c]) * vc
                v[i, c] = vc
    return w


@attrs.frozen
class AffineGrip(Model):
    """Elements of the given faces move with the velocity of a homogeneous deformation,
    v_c = ramp(t) * strain_rate_c * (X_c - origin_c) (X the reference position).

    An end face of the hexagonal lattice is a zig-zag of two element rows; `fixed` and
    `velocity` move both rows together, which is not the uniform strain field and raises the
    stress a few rows in by 3-11 % (docs/validation.md §9.1, §10.1). This grip moves every face
    element as the uniform field would, so a uniaxial test is uniform up to its ends: a grip
    that deforms with the specimen (docs/theory.md §9.6).
    """

    kind = "boundary"
    name = "affine-grip"

    faces: tuple[str, ...] = param(("bottom", "top"), doc="lattice faces gripped")
    strain_rate: tuple[float, float] = param((0.0, 0.0), units="1/s",
                                             doc="engineering strain rate (axis 0, axis 1)")
    origin: tuple[float, float] = param((0.0, 0.0), units="m",
                                        doc="reference point that does not move")
    components: tuple[str, ...] = param(("all",), doc="constrained components: names or 'all'")
    ramp_time: float = param(0.0, units="s", doc="linear ramp from rest; 0 = immediate",
                             validator=non_negative)

    def setup(self, ctx: SetupContext) -> Setup:
        key = ctx.key
        if not self.faces:
            raise SceneError(f"{key}.faces", "at least one face is needed",
                             allowed=sorted(ctx.lattice.faces))
        elements = np.unique(np.concatenate([_face_elements(ctx, f, key) for f in self.faces]))
        m0, m1 = _mask(ctx, self.components, key)
        params = np.array([m0, m1, *self.strain_rate, *self.origin, self.ramp_time])
        kernel = Kernel("constrain", constrain_affine,
                        ("t", "v", "X", "mass", "self.elements", "self.params"),
                        energy="boundary_work")
        return Setup(arrays={"elements": elements, "params": params}, kernels=[kernel])


MODELS = (RigidWall, FixedFace, PrescribedVelocity, AffineGrip)
