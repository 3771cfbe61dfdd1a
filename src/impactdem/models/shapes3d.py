"""Three-dimensional body shapes: box, cylinder, sphere, convex polyhedron (half-spaces) and
unions / differences / intersections of them (``csg-3d``), optionally cut by symmetry planes.

Every shape has ``space = "3d"``, a bounding box (``origin`` = lower corner (x, y, z) and
``extent`` = sizes (x, y, z), both [m]), a signed distance ``signed_distance(points)`` [m]
(negative inside; exact for box, cylinder and sphere; for the polyhedron exact inside and a
lower bound outside; for ``csg-3d`` the min / max combination of its parts', whose sign is exact)
and ``contains(points, tol=0)`` on (n, 3) points. ``across`` [m] is the length that the
lattice's ``elements_across`` divides.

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
from collections.abc import Mapping

import attrs
import numpy as np

from ..errors import SceneError
from ..interfaces import Model
from ..params import ParamError, finite, param, positive
from .shapes import PART_OPS, _parts  # the 2D csg's part tables and operations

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


def _tuples(v):
    """Nested lists -> nested tuples (hashable, as TOML input arrives)."""
    if isinstance(v, list | tuple):
        return tuple(_tuples(x) for x in v)
    return v


def _point3(v):
    return tuple(float(c) for c in v) if isinstance(v, list | tuple) else v


_SYMMETRY_POINT = dict(units="m", doc="point (x, y, z) the symmetry planes pass through",
                       validator=_vector3, converter=_point3)


def _symmetric(body, n: int = 24) -> str | None:
    """The first axis of ``body.symmetry`` about whose plane the uncut body is not mirror
    symmetric (checked on an n^3 grid of its bounding box, points off the boundary), or None."""
    lo, hi = body._full_box()
    g = [np.linspace(lo[a], hi[a], n) for a in range(3)]
    p = np.stack(np.meshgrid(*g, indexing="ij"), axis=-1).reshape(-1, 3)
    d = body._full_sdf(p)
    size = float(np.max(hi - lo))
    for ax in body.symmetry:
        k = AXES.index(ax)
        q = p.copy()
        q[:, k] = 2.0 * body.centre[k] - q[:, k]
        e = body._full_sdf(q)
        clear = (np.abs(d) > 1e-6 * size) & (np.abs(e) > 1e-6 * size)
        if np.any((d[clear] < 0) != (e[clear] < 0)):
            return ax
    return None


class _Cut3D(_Region3D):
    """Bounding box of the uncut body (``_full_box``) cut by the symmetry planes through
    ``symmetry_point``; the body must be mirror symmetric about every one of them."""

    @property
    def centre(self) -> tuple[float, float, float]:
        return self.symmetry_point

    def _check_symmetry(self) -> None:
        ax = _symmetric(self) if self.symmetry else None
        if ax is not None:
            raise ParamError("symmetry", list(self.symmetry), f"the body is not mirror "
                             f"symmetric about the plane {ax} = "
                             f"{self.symmetry_point[AXES.index(ax)]:g} m through "
                             f"symmetry_point; a symmetry cut needs a symmetric body")

    @property
    def origin(self) -> tuple[float, float, float]:
        lo, hi = self._full_box()
        return self._bounds(tuple(lo), tuple(hi))[0]

    @property
    def extent(self) -> tuple[float, float, float]:
        lo, hi = self._full_box()
        return self._bounds(tuple(lo), tuple(hi))[1]


def _unit_faces(faces) -> np.ndarray:
    f = np.asarray(faces, dtype=float)
    norm = np.linalg.norm(f[:, :3], axis=1)
    return f / norm[:, None]


def _check_faces(value) -> np.ndarray:
    try:
        f = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParamError("faces", value, "must be a list of [nx, ny, nz, d] half-spaces "
                         "n . x <= d [1, 1, 1, m]") from None
    if f.ndim != 2 or f.shape[1] != 4 or f.shape[0] < 4:
        raise ParamError("faces", value, "must be a list of at least 4 [nx, ny, nz, d] "
                         "half-spaces n . x <= d")
    if not np.all(np.isfinite(f)):
        raise ParamError("faces", value, "must be finite numbers")
    bad = np.flatnonzero(np.linalg.norm(f[:, :3], axis=1) == 0.0)
    if bad.size:
        raise ParamError(f"faces.{int(bad[0])}", value[int(bad[0])], "has a zero normal")
    return _unit_faces(f)


@attrs.frozen
class Polyhedron(_Cut3D, Model):
    """Convex polyhedron: the intersection of the half-spaces n . x <= d given as ``faces``
    [[nx, ny, nz, d], ...] (n need not be a unit vector; d is then in m times |n|). It must be
    bounded and have an interior. Faces normal to an axis are planar faces of the lattice (cells
    halved exactly, like a box's); the others are treated as the curved surface of a cylinder
    (``clip_volume`` gives their cells the body's part nearest to the centre)."""

    kind = "shape"
    name = "polyhedron"

    faces: tuple[tuple[float, float, float, float], ...] = param(
        doc="half-spaces [[nx, ny, nz, d], ...]: the body is n . x <= d for every face "
            "(n dimensionless, d [m] times |n|)", converter=_tuples)
    symmetry: tuple[str, ...] = param((), doc="model only the side >= symmetry_point of these "
                                      "planes (the polyhedron must be symmetric about them)",
                                      validator=_axes)
    symmetry_point: tuple[float, float, float] = param((0.0, 0.0, 0.0), **_SYMMETRY_POINT)
    velocity: tuple[float, float, float] = param((0.0, 0.0, 0.0), **_VELOCITY)
    _geom: tuple = attrs.field(init=False, eq=False, repr=False, default=())

    def __attrs_post_init__(self):
        from scipy.optimize import linprog
        from scipy.spatial import ConvexHull, HalfspaceIntersection

        f = _check_faces(self.faces)
        A, b = f[:, :3], f[:, 3]
        # Chebyshev centre: max r with n . x + r <= d (unit n): the largest inscribed ball
        res = linprog(np.r_[0.0, 0.0, 0.0, -1.0], A_ub=np.c_[A, np.ones(len(b))], b_ub=b,
                      bounds=[(None, None)] * 3 + [(0.0, None)])
        if res.status == 3:
            raise ParamError("faces", self.faces, "the half-spaces do not bound the body "
                             "(unbounded)")
        if res.status != 0 or res.x[3] <= 0.0:
            raise ParamError("faces", self.faces, "the half-spaces leave no interior (an "
                             "empty or flat polyhedron)")
        inner = res.x[:3]
        for a in range(3):  # bounded along every axis
            for sgn in (1.0, -1.0):
                c = np.zeros(3)
                c[a] = -sgn
                r = linprog(c, A_ub=A, b_ub=b, bounds=[(None, None)] * 3)
                if r.status == 3:
                    raise ParamError("faces", self.faces, f"the half-spaces do not bound the "
                                     f"body along {'+' if sgn > 0 else '-'}{AXES[a]}")
        hs = HalfspaceIntersection(np.c_[A, -b], inner)
        hull = ConvexHull(hs.intersections)
        verts = hs.intersections
        object.__setattr__(self, "_geom", (f, verts.min(axis=0), verts.max(axis=0),
                                           float(hull.volume)))
        self._check_symmetry()

    def _full_box(self):
        return self._geom[1], self._geom[2]

    @property
    def across(self) -> float:
        """[m] the length elements_across divides: the x extent of the uncut polyhedron."""
        lo, hi = self._full_box()
        return float(hi[0] - lo[0])

    @property
    def volume(self) -> float:
        """[m^3] of the modelled part (convex hull of the vertices, exact)."""
        return self._geom[3] / 2 ** len(self.symmetry)

    def _axis_faces(self) -> np.ndarray:
        n = self._geom[0][:, :3]
        return np.isclose(np.abs(n).max(axis=1), 1.0, rtol=0.0, atol=1e-12)

    def planes(self) -> list[tuple[int, float]]:
        f = self._geom[0]
        out = super().planes()
        for row in f[self._axis_faces()]:
            a = int(np.argmax(np.abs(row[:3])))
            out.append((a, float(row[3] * np.sign(row[a]))))
        return out

    def curved_distance(self, points) -> np.ndarray:
        """Signed distance [m] to the faces not normal to an axis (their half-spaces' max;
        -inf everywhere when every face is normal to an axis)."""
        p = points3(points)
        f = self._geom[0][~self._axis_faces()]
        if not f.shape[0]:
            return np.full(p.shape[0], -np.inf)
        return (p @ f[:, :3].T - f[:, 3]).max(axis=1)

    def _full_sdf(self, p):
        f = self._geom[0]
        return (p @ f[:, :3].T - f[:, 3]).max(axis=1)


#: keys of the body, not of a part
BODY_KEYS = ("symmetry", "symmetry_point", "velocity")


def _part_shapes() -> dict:
    return {"box": Box, "cylinder-3d": Cylinder3D, "sphere": Sphere, "polyhedron": Polyhedron}


@attrs.frozen
class Csg3D(_Cut3D, Model):
    """Unions, differences and intersections of boxes, cylinders, spheres and convex
    polyhedra (the scene syntax of the 2D ``csg``: a list of part tables).

    Parts are applied in order: the first part is the start, each later one is added
    (``op = "union"``, the default), cut out (``"difference"``) or intersected
    (``"intersection"``). Each part is a table with ``shape`` = box, cylinder-3d, sphere or
    polyhedron and that shape's keys; ``symmetry``, ``symmetry_point`` and ``velocity`` belong to
    the body. The bounding box is that of the union parts. Every cell near the body's surface
    is a "curved" one for the lattice (``clip_volume`` gives it the body's part nearest to its
    centre; faces on lattice planes come out exact)."""

    kind = "shape"
    name = "csg-3d"

    parts: tuple[dict, ...] = param(
        doc="list of tables: shape (box, cylinder-3d, sphere, polyhedron), op (union, "
            "difference, intersection; the first part must be a union) and the shape's keys",
        converter=_parts)
    symmetry: tuple[str, ...] = param((), doc="model only the side >= symmetry_point of these "
                                      "planes (the body must be symmetric about them)",
                                      validator=_axes)
    symmetry_point: tuple[float, float, float] = param((0.0, 0.0, 0.0), **_SYMMETRY_POINT)
    velocity: tuple[float, float, float] = param((0.0, 0.0, 0.0), **_VELOCITY)
    _solids: tuple = attrs.field(init=False, eq=False, repr=False, default=())

    def __attrs_post_init__(self):
        from ..config.loader import structure

        shapes = _part_shapes()
        if not isinstance(self.parts, tuple) or not self.parts:
            raise ParamError("parts", self.parts, "must be a non-empty list of tables")
        solids = []
        for i, part in enumerate(self.parts):
            key = f"parts.{i}"
            if not isinstance(part, Mapping):
                raise ParamError(key, part, "must be a table (shape = ..., op = ..., ...)")
            shape = part.get("shape")
            if shape not in shapes:
                raise ParamError(f"{key}.shape", shape, "is missing or not a part shape",
                                 allowed=tuple(shapes))
            op = part.get("op", "union")
            if op not in PART_OPS:
                raise ParamError(f"{key}.op", op, "is not an allowed operation",
                                 allowed=PART_OPS)
            if i == 0 and op != "union":
                raise ParamError(f"{key}.op", op, "the first part starts the body: it must be "
                                 "a union")
            for k in BODY_KEYS:
                if k in part:
                    raise ParamError(f"{key}.{k}", part[k], "is a key of the body, not of a "
                                     "part")
            try:
                solid = structure(shapes[shape], dict(part), key, skip=("shape", "op"))
            except SceneError as e:
                raise ParamError(e.key, e.value, e.problem, e.allowed) from None
            solids.append((op, solid))
        object.__setattr__(self, "_solids", tuple(solids))
        lo, hi = self._full_box()
        g = [np.linspace(lo[a], hi[a], 33) for a in range(3)]
        p = np.stack(np.meshgrid(*g, indexing="ij"), axis=-1).reshape(-1, 3)
        if not np.any(self._full_sdf(p) <= 0.0):
            raise ParamError("parts", self.parts, "the parts leave an empty body")
        self._check_symmetry()

    def _full_box(self):
        los, his = [], []
        for op, s in self._solids:
            if op == "union":
                lo = np.asarray(s.origin, dtype=float)
                los.append(lo)
                his.append(lo + np.asarray(s.extent, dtype=float))
        return np.min(los, axis=0), np.max(his, axis=0)

    @property
    def across(self) -> float:
        """[m] the length elements_across divides: the first part's ``across``."""
        return float(self._solids[0][1].across)

    @property
    def volume(self) -> float:
        """[m^3] of the modelled part, estimated by the midpoint rule on a grid of 96 points
        along the longest side of the bounding box (the lattice's ``fit_volume`` scales to
        it; error ~ surface x (grid step / 2) / volume, e.g. 0.2 % for a sphere minus a box)."""
        lo, hi = np.asarray(self.origin), np.asarray(self.origin) + np.asarray(self.extent)
        step = float(np.max(hi - lo)) / 96
        n = np.maximum(1, np.ceil((hi - lo) / step).astype(int))
        d = (hi - lo) / n
        axes = [lo[a] + (np.arange(n[a]) + 0.5) * d[a] for a in range(3)]
        gx, gy = np.meshgrid(axes[0], axes[1], indexing="ij")
        inside = 0
        for z in axes[2]:
            p = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)], axis=1)
            inside += int(np.count_nonzero(self.contains(p)))
        return inside * float(np.prod(d))

    def curved_distance(self, points) -> np.ndarray:
        """Signed distance [m] to the body's whole surface (every face is resampled)."""
        return self._full_sdf(points3(points))

    def _full_sdf(self, p):
        d = None
        for op, s in self._solids:
            e = s.signed_distance(p)
            if d is None:
                d = e
            elif op == "union":
                d = np.minimum(d, e)
            elif op == "difference":
                d = np.maximum(d, -e)
            else:
                d = np.maximum(d, e)
        return d


MODELS = (Box, Cylinder3D, Sphere, Polyhedron, Csg3D)


def _no_2d_kit(cls):
    """The shape conformance kit (impactdem.testing.shape) fills shapes with the 2D hexagonal
    lattice; 3D shapes are checked in tests/test_3d_lattice.py instead."""
    return []


for _cls in MODELS:
    _cls.conformance_examples = classmethod(_no_2d_kit)
