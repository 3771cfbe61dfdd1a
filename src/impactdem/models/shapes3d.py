"""Three-dimensional body shapes: box, cylinder and sphere, optionally cut by symmetry planes.

Every shape has ``space = "3d"``, a bounding box (``origin`` = lower corner (x, y, z) and
``extent`` = sizes (x, y, z), both [m]), a signed distance ``signed_distance(points)`` [m]
(negative inside, exact for these primitives) and ``contains(points, tol=0)`` on (n, 3) points.
``across`` [m] is the length that the lattice's ``elements_across`` divides.

Symmetry (``symmetry``, cylinder and sphere): the body is cut by the planes through its centre
normal to the listed axes and only the part on the positive side is modelled, e.g. a quarter
cylinder with ``symmetry = ["x", "y"]``. The cut planes are lattice mirror planes of the
:mod:`impactdem.models.lattices.fcc` lattice; a ``symmetry-plane`` boundary condition on the faces
``symmetry-x`` / ``symmetry-y`` / ``symmetry-z`` makes the model the exact image of the whole
body in symmetric motion (docs/theory.md §11).

The initial velocity of a 3D body is its ``velocity`` (x, y, z) [m/s]: the scene's
``initial.velocity`` has two components (the 2D planes) and must stay zero for a 3D body.
"""

from __future__ import annotations

import math

import attrs
import numpy as np

from ..errors import SceneError
from ..interfaces import Model
from ..params import ParamError, finite, param, positive

SPACE = "3d"
AXES = ("x", "y", "z")


def points3(points) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points must have shape (n, 3), got {p.shape}")
    return p


def _axes(inst, attribute, value):
    if not isinstance(value, tuple) or any(a not in AXES for a in value) \
            or len(set(value)) != len(value):
        raise ParamError(attribute.name, value, "must be a list of distinct axes", AXES)


def _vector3(inst, attribute, value):
    ok = isinstance(value, tuple) and len(value) == 3 and all(
        isinstance(v, int | float) and math.isfinite(v) for v in value)
    if not ok:
        raise ParamError(attribute.name, value, "must be 3 finite numbers (x, y, z)")


def box_sdf(p: np.ndarray, lo, hi) -> np.ndarray:
    """Exact signed distance to the axis-aligned box [lo, hi] [m]."""
    c = 0.5 * (np.asarray(lo, float) + np.asarray(hi, float))
    half = 0.5 * (np.asarray(hi, float) - np.asarray(lo, float))
    q = np.abs(p - c) - half
    return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)


class _Region3D:
    """Shared behaviour: containment, symmetry cut, initial velocity."""

    space = SPACE
    fills_box = False
    symmetry: tuple[str, ...] = ()

    def _full_sdf(self, p: np.ndarray) -> np.ndarray:  # pragma: no cover - overridden
        raise NotImplementedError

    @property
    def centre(self) -> tuple[float, float, float]:  # pragma: no cover - overridden
        raise NotImplementedError

    def signed_distance(self, points) -> np.ndarray:
        """Signed distance [m] to the modelled part (the body cut by its symmetry planes)."""
        p = points3(points)
        d = self._full_sdf(p)
        for a in self.symmetry:  # intersection with the half spaces x_a >= centre_a
            k = AXES.index(a)
            d = np.maximum(d, self.centre[k] - p[:, k])
        return d

    def contains(self, points, tol: float = 0.0) -> np.ndarray:
        """(n,) bool: points (n, 3) [m] inside the modelled part or within ``tol`` [m] of it."""
        return self.signed_distance(points) <= tol

    def symmetry_planes(self) -> dict[str, float]:
        """Axis name -> coordinate [m] of each symmetry plane of the modelled part."""
        return {a: self.centre[AXES.index(a)] for a in self.symmetry}

    def planes(self) -> list[tuple[int, float]]:
        """Planar faces of the modelled part: (axis index, coordinate [m]) (symmetry planes and
        the flat faces of the primitive)."""
        return [(AXES.index(a), c) for a, c in self.symmetry_planes().items()]

    def _bounds(self, lo, hi):
        lo, hi = list(lo), list(hi)
        for a in self.symmetry:
            lo[AXES.index(a)] = self.centre[AXES.index(a)]
        return tuple(lo), tuple(h - low for h, low in zip(hi, lo, strict=True))

    def build_lattice(self, lattice):
        """The lattice of this body (Simulation calls it instead of ``lattice.build``): only a
        3D lattice (``space_3d = True``, e.g. fcc) can fill a 3D body."""
        if not getattr(lattice, "space_3d", False):
            raise SceneError("lattice.model", "a 3D body needs a 3D lattice",
                             value=getattr(lattice, "name", None), allowed=["fcc"])
        return lattice.build(self)

    def initial_velocity(self, lattice, velocity) -> np.ndarray:
        """(n, 3) initial velocity [m/s]: ``velocity`` of the body (the scene's two-component
        ``initial.velocity`` must be zero for a 3D body)."""
        if any(float(c) != 0.0 for c in velocity):
            raise SceneError("initial.velocity", "a 3D body takes its initial velocity from "
                             "body.velocity (x, y, z); initial.velocity has two components "
                             "and must stay zero", value=list(velocity))
        v = np.zeros((lattice.n_elements, 3))
        v[:] = self.velocity
        return v


_VELOCITY = dict(units="m/s", doc="initial velocity of the whole body (x, y, z)",
                 validator=_vector3, converter=lambda v: tuple(float(c) for c in v)
                 if isinstance(v, list | tuple) else v)


@attrs.frozen
class Box(_Region3D, Model):
    """Axis-aligned box [x0, x0 + lx] x [y0, y0 + ly] x [z0, z0 + lz] [m]."""

    kind = "shape"
    name = "box"
    fills_box = True

    lx: float = param(units="m", doc="size along x", validator=positive)
    ly: float = param(units="m", doc="size along y", validator=positive)
    lz: float = param(units="m", doc="size along z", validator=positive)
    x0: float = param(0.0, units="m", doc="x of the lower corner", validator=finite)
    y0: float = param(0.0, units="m", doc="y of the lower corner", validator=finite)
    z0: float = param(0.0, units="m", doc="z of the lower corner", validator=finite)
    velocity: tuple[float, float, float] = param((0.0, 0.0, 0.0), **_VELOCITY)

    @property
    def origin(self) -> tuple[float, float, float]:
        return self.x0, self.y0, self.z0

    @property
    def extent(self) -> tuple[float, float, float]:
        return self.lx, self.ly, self.lz

    @property
    def centre(self) -> tuple[float, float, float]:
        return tuple(o + 0.5 * e for o, e in zip(self.origin, self.extent, strict=True))

    @property
    def across(self) -> float:
        """[m] the length elements_across divides: lx."""
        return self.lx

    @property
    def volume(self) -> float:
        """[m^3]"""
        return self.lx * self.ly * self.lz

    def planes(self) -> list[tuple[int, float]]:
        return [(a, o + s * e) for a, (o, e) in enumerate(zip(self.origin, self.extent,
                                                              strict=True)) for s in (0, 1)]

    def _full_sdf(self, p):
        return box_sdf(p, self.origin, tuple(o + e for o, e in
                                             zip(self.origin, self.extent, strict=True)))


@attrs.frozen
class Cylinder3D(_Region3D, Model):
    """Solid circular cylinder along z, axis through (cx, cy), from z0 to z0 + length [m];
    ``symmetry = ["x", "y"]`` models the quarter x >= cx, y >= cy."""

    kind = "shape"
    name = "cylinder-3d"

    radius: float = param(units="m", doc="cylinder radius", validator=positive)
    length: float = param(units="m", doc="cylinder length along z", validator=positive)
    z0: float = param(0.0, units="m", doc="z of the bottom end face", validator=finite)
    cx: float = param(0.0, units="m", doc="x of the axis", validator=finite)
    cy: float = param(0.0, units="m", doc="y of the axis", validator=finite)
    symmetry: tuple[str, ...] = param((), doc="model only the side x >= cx / y >= cy of these "
                                      "symmetry planes through the axis", validator=_axes)
    velocity: tuple[float, float, float] = param((0.0, 0.0, 0.0), **_VELOCITY)

    def __attrs_post_init__(self):
        if "z" in self.symmetry:
            raise ParamError("symmetry", self.symmetry, "a cylinder's symmetry planes contain "
                             "its axis", ("x", "y"))

    @property
    def centre(self) -> tuple[float, float, float]:
        return self.cx, self.cy, self.z0 + 0.5 * self.length

    @property
    def origin(self) -> tuple[float, float, float]:
        return self._bounds((self.cx - self.radius, self.cy - self.radius, self.z0),
                            (self.cx + self.radius, self.cy + self.radius,
                             self.z0 + self.length))[0]

    @property
    def extent(self) -> tuple[float, float, float]:
        return self._bounds((self.cx - self.radius, self.cy - self.radius, self.z0),
                            (self.cx + self.radius, self.cy + self.radius,
                             self.z0 + self.length))[1]

    @property
    def across(self) -> float:
        """[m] the length elements_across divides: the radius."""
        return self.radius

    @property
    def volume(self) -> float:
        """[m^3] of the modelled part."""
        return math.pi * self.radius ** 2 * self.length / 2 ** len(self.symmetry)

    def planes(self) -> list[tuple[int, float]]:
        return super().planes() + [(2, self.z0), (2, self.z0 + self.length)]

    def curved_distance(self, points) -> np.ndarray:
        """Signed distance [m] to the curved (side) surface alone, r - radius."""
        p = points3(points)
        return np.hypot(p[:, 0] - self.cx, p[:, 1] - self.cy) - self.radius

    def _full_sdf(self, p):
        r = np.hypot(p[:, 0] - self.cx, p[:, 1] - self.cy)
        dr = r - self.radius
        dz = np.abs(p[:, 2] - (self.z0 + 0.5 * self.length)) - 0.5 * self.length
        q = np.stack([dr, dz], axis=1)
        return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)


@attrs.frozen
class Sphere(_Region3D, Model):
    """Solid sphere of centre (cx, cy, cz) [m]; ``symmetry`` cuts it by planes through the
    centre (["x", "y", "z"]: one eighth)."""

    kind = "shape"
    name = "sphere"

    radius: float = param(units="m", doc="sphere radius", validator=positive)
    cx: float = param(0.0, units="m", doc="x of the centre", validator=finite)
    cy: float = param(0.0, units="m", doc="y of the centre", validator=finite)
    cz: float = param(0.0, units="m", doc="z of the centre", validator=finite)
    symmetry: tuple[str, ...] = param((), doc="model only the side >= centre of these "
                                      "symmetry planes", validator=_axes)
    velocity: tuple[float, float, float] = param((0.0, 0.0, 0.0), **_VELOCITY)

    @property
    def centre(self) -> tuple[float, float, float]:
        return self.cx, self.cy, self.cz

    def _raw_bounds(self):
        c, r = np.asarray(self.centre), self.radius
        return tuple(c - r), tuple(c + r)

    @property
    def origin(self) -> tuple[float, float, float]:
        return self._bounds(*self._raw_bounds())[0]

    @property
    def extent(self) -> tuple[float, float, float]:
        return self._bounds(*self._raw_bounds())[1]

    @property
    def across(self) -> float:
        """[m] the length elements_across divides: the radius."""
        return self.radius

    @property
    def volume(self) -> float:
        """[m^3] of the modelled part."""
        return 4.0 / 3.0 * math.pi * self.radius ** 3 / 2 ** len(self.symmetry)

    def curved_distance(self, points) -> np.ndarray:
        """Signed distance [m] to the sphere surface alone."""
        return self._full_sdf(points3(points))

    def _full_sdf(self, p):
        return np.linalg.norm(p - np.asarray(self.centre), axis=1) - self.radius


MODELS = (Box, Cylinder3D, Sphere)


def _no_2d_kit(cls):
    """The shape conformance kit (impactdem.testing.shape) fills shapes with the 2D hexagonal
    lattice; 3D shapes are checked in tests/test_3d_lattice.py instead."""
    return []


for _cls in MODELS:
    _cls.conformance_examples = classmethod(_no_2d_kit)
