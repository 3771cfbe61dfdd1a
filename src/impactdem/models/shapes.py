"""Body shapes: what region of the modelled plane the lattice fills (SI units).

Every shape has ``space`` ("axisymmetric": the (r, z) half-plane r >= 0, revolved about z;
"plane-strain": the (x, y) plane with an out-of-plane ``thickness``), a bounding box
(``origin`` = lower corner, ``extent`` = (across, along) sizes, both [m]), a signed distance
``signed_distance(points)`` [m] (negative inside; exact for the primitives, a bound with the
right sign for ``csg``) and ``contains(points, tol=0)``: True where the signed distance is
<= ``tol`` (so points on the boundary are inside).

The cylinder and the rectangle fill their bounding box (``fills_box = True``): the lattice is
the box lattice as it always was. For the other shapes the lattice keeps the elements whose
centre lies inside the shape (:mod:`impactdem.models.lattices.hexagonal`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import attrs
import numpy as np

from ..interfaces import Model
from ..params import ParamError, finite, param, positive

SPACES = ("plane-strain", "axisymmetric")


# --- geometry helpers (vectorised over points) -------------------------------------------------

def _points(points) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"points must have shape (n, 2), got {p.shape}")
    return p


def _box_sdf(p: np.ndarray, lo, hi) -> np.ndarray:
    c = 0.5 * (np.asarray(lo) + np.asarray(hi))
    half = 0.5 * (np.asarray(hi) - np.asarray(lo))
    q = np.abs(p - c) - half
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    return outside + np.minimum(q.max(axis=1), 0.0)


def _rings_sdf(p: np.ndarray, rings: list[np.ndarray]) -> np.ndarray:
    """Signed distance to the region bounded by ``rings`` under the even-odd rule (an outer
    ring and holes inside it)."""
    dist = np.full(p.shape[0], np.inf)
    inside = np.zeros(p.shape[0], dtype=bool)
    for ring in rings:
        a = ring
        b = np.roll(ring, -1, axis=0)
        for (ax, ay), (bx, by) in zip(a, b, strict=True):
            ex, ey = bx - ax, by - ay
            px, py = p[:, 0] - ax, p[:, 1] - ay
            t = np.clip((px * ex + py * ey) / (ex * ex + ey * ey), 0.0, 1.0)
            dist = np.minimum(dist, np.hypot(px - t * ex, py - t * ey))
            crosses = (ay > p[:, 1]) != (by > p[:, 1])
            with np.errstate(divide="ignore", invalid="ignore"):
                x_at = ax + (p[:, 1] - ay) * ex / ey
            inside ^= crosses & (p[:, 0] < x_at)
    return np.where(inside, -dist, dist)


def _signed_area(ring: np.ndarray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _signed_moment_x(ring: np.ndarray) -> float:
    """Signed first moment of area about the y (z) axis, integral of x dA (positive for a
    counter-clockwise ring)."""
    x, y = ring[:, 0], ring[:, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    return float(np.sum((x + x1) * (x * y1 - x1 * y)) / 6.0)


def _orient(a, b, c) -> float:
    return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])


def _on_segment(a, b, c) -> bool:
    return (min(a[0], b[0]) <= c[0] <= max(a[0], b[0])
            and min(a[1], b[1]) <= c[1] <= max(a[1], b[1]))


def _segments_meet(p1, p2, p3, p4) -> bool:
    """True if the closed segments p1p2 and p3p4 share a point."""
    d1, d2 = _orient(p3, p4, p1), _orient(p3, p4, p2)
    d3, d4 = _orient(p1, p2, p3), _orient(p1, p2, p4)
    if ((d1 > 0) != (d2 > 0)) and d1 != 0 and d2 != 0 and ((d3 > 0) != (d4 > 0)) \
            and d3 != 0 and d4 != 0:
        return True
    return ((d1 == 0 and _on_segment(p3, p4, p1)) or (d2 == 0 and _on_segment(p3, p4, p2))
            or (d3 == 0 and _on_segment(p1, p2, p3)) or (d4 == 0 and _on_segment(p1, p2, p4)))


def _edges(ring: np.ndarray):
    return [(ring[k], ring[(k + 1) % len(ring)]) for k in range(len(ring))]


def _check_ring(name: str, value, ring) -> np.ndarray:
    """A simple polygon ring of at least 3 distinct vertices with non-zero area."""
    try:
        r = np.asarray(ring, dtype=float)
    except (TypeError, ValueError):
        raise ParamError(name, value, "must be a list of [x, y] vertices [m]") from None
    if r.ndim != 2 or r.shape[1] != 2 or r.shape[0] < 3:
        raise ParamError(name, value, "must be a list of at least 3 [x, y] vertices [m]")
    if not np.all(np.isfinite(r)):
        raise ParamError(name, value, "vertices must be finite numbers [m]")
    n = r.shape[0]
    for k in range(n):
        if np.array_equal(r[k], r[(k + 1) % n]):
            raise ParamError(name, value, f"vertices {k} and {(k + 1) % n} coincide")
    edges = _edges(r)
    for a in range(n):
        for b in range(a + 2, n):
            if a == 0 and b == n - 1:
                continue  # adjacent through the closing edge
            if _segments_meet(*edges[a], *edges[b]):
                raise ParamError(name, value, f"the polygon intersects itself (edges {a} and "
                                 f"{b}); give the vertices in order around the boundary")
    if abs(_signed_area(r)) <= 1e-14 * float(np.ptp(r, axis=0).max()) ** 2:
        raise ParamError(name, value, "the polygon has zero area")
    return r


def _tuples(v):
    """Nested lists -> nested tuples (hashable, as TOML input arrives)."""
    if isinstance(v, list | tuple):
        return tuple(_tuples(x) for x in v)
    return v


def _rings_meet(r1: np.ndarray, r2: np.ndarray) -> bool:
    return any(_segments_meet(*e1, *e2) for e1 in _edges(r1) for e2 in _edges(r2))


class _Region:
    """Shared behaviour of shapes: containment from the signed distance."""

    fills_box = False

    def signed_distance(self, points) -> np.ndarray:  # pragma: no cover - overridden
        raise NotImplementedError

    def contains(self, points, tol: float = 0.0) -> np.ndarray:
        """(n,) bool: points (n, 2) [m] inside the shape or within ``tol`` [m] of it."""
        return self.signed_distance(_points(points)) <= tol


# --- the box shapes (their lattices are the box lattice, unchanged) ------------------------------

@attrs.frozen
class Cylinder(_Region, Model):
    """Solid cylinder about the z axis, modelled axisymmetrically with ring elements."""

    kind = "shape"
    name = "cylinder"
    space = "axisymmetric"
    fills_box = True

    radius: float = param(units="m", doc="cylinder radius", validator=positive)
    length: float = param(units="m", doc="cylinder length along z", validator=positive)
    base: float = param(0.0, units="m", doc="z of the bottom end face", validator=finite)

    @property
    def extent(self) -> tuple[float, float]:
        """(across, along): the size the lattice must fill in (r, z)."""
        return self.radius, self.length

    @property
    def origin(self) -> tuple[float, float]:
        return 0.0, self.base

    @property
    def volume(self) -> float:
        """[m^3]"""
        return math.pi * self.radius ** 2 * self.length

    def signed_distance(self, points) -> np.ndarray:
        return _box_sdf(_points(points), (0.0, self.base), (self.radius, self.base + self.length))


@attrs.frozen
class Rectangle(_Region, Model):
    """Rectangle in the (x, y) plane, modelled in plane strain with a unit-free thickness."""

    kind = "shape"
    name = "rectangle"
    space = "plane-strain"
    fills_box = True

    width: float = param(units="m", doc="size along x", validator=positive)
    height: float = param(units="m", doc="size along y", validator=positive)
    x0: float = param(0.0, units="m", doc="x of the left face", validator=finite)
    y0: float = param(0.0, units="m", doc="y of the bottom face", validator=finite)
    thickness: float = param(1.0, units="m", doc="out-of-plane thickness", validator=positive)

    @property
    def extent(self) -> tuple[float, float]:
        return self.width, self.height

    @property
    def origin(self) -> tuple[float, float]:
        return self.x0, self.y0

    @property
    def area(self) -> float:
        return self.width * self.height

    @property
    def volume(self) -> float:
        """[m^3]"""
        return self.area * self.thickness

    def signed_distance(self, points) -> np.ndarray:
        return _box_sdf(_points(points), (self.x0, self.y0),
                        (self.x0 + self.width, self.y0 + self.height))


# --- general shapes ----------------------------------------------------------------------------

@attrs.frozen
class Disc(_Region, Model):
    """Circular disc in the (x, y) plane, plane strain.

    A cylinder lying across the plane: the Brazilian disc, a rod projectile.
    """

    kind = "shape"
    name = "disc"
    space = "plane-strain"

    radius: float = param(units="m", doc="disc radius", validator=positive)
    center: tuple[float, float] = param((0.0, 0.0), units="m", doc="centre (x, y)")
    thickness: float = param(1.0, units="m", doc="out-of-plane thickness", validator=positive)

    def __attrs_post_init__(self):
        if not all(math.isfinite(c) for c in self.center):
            raise ParamError("center", self.center, "must be two finite numbers [m]")

    @property
    def extent(self) -> tuple[float, float]:
        return 2.0 * self.radius, 2.0 * self.radius

    @property
    def origin(self) -> tuple[float, float]:
        return self.center[0] - self.radius, self.center[1] - self.radius

    @property
    def area(self) -> float:
        return math.pi * self.radius ** 2

    @property
    def volume(self) -> float:
        """[m^3]"""
        return self.area * self.thickness

    def signed_distance(self, points) -> np.ndarray:
        p = _points(points)
        return np.hypot(p[:, 0] - self.center[0], p[:, 1] - self.center[1]) - self.radius


@attrs.frozen
class Polygon(_Region, Model):
    """Polygon with optional polygonal holes, plane strain or axisymmetric.

    Plane strain: in the (x, y) plane; axisymmetric: in the (r, z) half-plane (every vertex
    r >= 0), revolved about z (a hole then is a toroidal cavity). The boundary must be simple
    (no self-intersection); holes lie strictly inside it and do not touch each other.
    """

    kind = "shape"
    name = "polygon"

    vertices: tuple[tuple[float, float], ...] = param(
        units="m", doc="outer boundary, [[x, y], ...] in order (either orientation)",
        converter=_tuples)
    holes: tuple[tuple[tuple[float, float], ...], ...] = param(
        (), units="m", doc="holes, each a list of [x, y] vertices strictly inside the outer "
                           "boundary, not touching each other", converter=_tuples)
    space: str = param("plane-strain", doc="modelled space", choices=SPACES)
    thickness: float = param(1.0, units="m", doc="out-of-plane thickness (plane strain)",
                             validator=positive)
    _rings: tuple = attrs.field(init=False, eq=False, repr=False, default=())

    def __attrs_post_init__(self):
        outer = _check_ring("vertices", self.vertices, self.vertices)
        if self.space == "axisymmetric" and outer[:, 0].min() < 0.0:
            k = int(np.argmin(outer[:, 0]))
            raise ParamError("vertices", self.vertices, f"vertex {k} has r = "
                             f"{outer[k, 0]:.6g} < 0; an axisymmetric section lies in r >= 0")
        rings = [outer]
        for h, hole in enumerate(self.holes):
            key = f"holes.{h}"
            r = _check_ring(key, hole, hole)
            if _rings_meet(r, outer):
                raise ParamError(key, hole, "the hole touches or crosses the outer boundary")
            if _rings_sdf(r[:1], [outer])[0] >= 0.0:
                raise ParamError(key, hole, "the hole lies outside the outer boundary")
            for g, other in enumerate(rings[1:]):
                if (_rings_meet(r, other) or _rings_sdf(r[:1], [other])[0] < 0.0
                        or _rings_sdf(other[:1], [r])[0] < 0.0):
                    raise ParamError(key, hole, f"the hole overlaps hole {g}")
            rings.append(r)
        object.__setattr__(self, "_rings", tuple(rings))

    @property
    def extent(self) -> tuple[float, float]:
        lo, hi = self._rings[0].min(axis=0), self._rings[0].max(axis=0)
        return float(hi[0] - lo[0]), float(hi[1] - lo[1])

    @property
    def origin(self) -> tuple[float, float]:
        lo = self._rings[0].min(axis=0)
        return float(lo[0]), float(lo[1])

    @property
    def area(self) -> float:
        """Section area [m^2] (outer minus holes)."""
        outer, *holes = self._rings
        return abs(_signed_area(outer)) - sum(abs(_signed_area(h)) for h in holes)

    @property
    def volume(self) -> float:
        """Body volume [m^3]: area x thickness, or 2 pi (integral of r dA) when revolved."""
        if self.space != "axisymmetric":
            return self.area * self.thickness
        moment = sum((1 if k == 0 else -1) * _signed_moment_x(r) * math.copysign(
            1.0, _signed_area(r)) for k, r in enumerate(self._rings))
        return 2.0 * math.pi * moment

    def signed_distance(self, points) -> np.ndarray:
        return _rings_sdf(_points(points), list(self._rings))


class _Table(dict):
    """A part's table, hashable so that the frozen shape holding it stays hashable."""

    def __hash__(self):
        return hash(_freeze(self))


def _freeze(v):
    if isinstance(v, Mapping):
        return tuple(sorted((k, _freeze(x)) for k, x in v.items()))
    if isinstance(v, list | tuple):
        return tuple(_freeze(x) for x in v)
    return v


def _parts(value):
    if not isinstance(value, list | tuple):
        return value
    return tuple(_Table(p) if isinstance(p, Mapping) else p for p in value)


PART_SHAPES = {"rectangle": Rectangle, "disc": Disc, "polygon": Polygon}
PART_OPS = ("union", "difference", "intersection")


@attrs.frozen
class Csg(_Region, Model):
    """Unions, differences and intersections of rectangles, discs and polygons.

    Parts are applied in order: the first part is the start, each later one is added
    (``op = "union"``, the default), cut out (``"difference"``) or intersected
    (``"intersection"``). Parts are tables with ``shape`` = rectangle (x0, y0, width, height),
    disc (center, radius) or polygon (vertices, holes), in the body's plane; in axisymmetry x
    is r, y is z and the result is clipped to r >= 0. ``space`` and ``thickness`` belong to the
    body, not to the parts. The bounding box is that of the union parts.
    """

    kind = "shape"
    name = "csg"

    parts: tuple[dict, ...] = param(
        doc="list of tables: shape (rectangle, disc, polygon), op (union, difference, "
            "intersection; the first part must be a union) and the shape's keys",
        converter=_parts)
    space: str = param("plane-strain", doc="modelled space", choices=SPACES)
    thickness: float = param(1.0, units="m", doc="out-of-plane thickness (plane strain)",
                             validator=positive)
    _solids: tuple = attrs.field(init=False, eq=False, repr=False, default=())

    def __attrs_post_init__(self):
        from ..config.loader import structure
        from ..errors import SceneError

        if not isinstance(self.parts, tuple) or not self.parts:
            raise ParamError("parts", self.parts, "must be a non-empty list of tables")
        solids = []
        for i, part in enumerate(self.parts):
            key = f"parts.{i}"
            if not isinstance(part, Mapping):
                raise ParamError(key, part, "must be a table (shape = ..., op = ..., ...)")
            shape = part.get("shape")
            if shape not in PART_SHAPES:
                raise ParamError(f"{key}.shape", shape, "is missing or not a part shape",
                                 allowed=tuple(PART_SHAPES))
            op = part.get("op", "union")
            if op not in PART_OPS:
                raise ParamError(f"{key}.op", op, "is not an allowed operation",
                                 allowed=PART_OPS)
            if i == 0 and op != "union":
                raise ParamError(f"{key}.op", op, "the first part starts the body: it must be "
                                 "a union")
            for k in ("space", "thickness"):
                if k in part:
                    raise ParamError(f"{key}.{k}", part[k], "is a key of the body, not of a "
                                     "part")
            try:
                solid = structure(PART_SHAPES[shape], dict(part), key, skip=("shape", "op"))
            except SceneError as e:
                raise ParamError(e.key, e.value, e.problem, e.allowed) from None
            solids.append((op, solid))
        object.__setattr__(self, "_solids", tuple(solids))
        if not np.any(self.contains(self._sample())):
            raise ParamError("parts", self.parts, "the parts leave an empty body")

    def _box(self) -> tuple[np.ndarray, np.ndarray]:
        los, his = [], []
        for op, s in self._solids:
            if op == "union":
                lo = np.asarray(s.origin, dtype=float)
                los.append(lo)
                his.append(lo + np.asarray(s.extent, dtype=float))
        lo, hi = np.min(los, axis=0), np.max(his, axis=0)
        if self.space == "axisymmetric":
            lo[0] = max(lo[0], 0.0)
        return lo, hi

    def _sample(self, n: int = 64) -> np.ndarray:
        lo, hi = self._box()
        g = np.linspace(0.0, 1.0, n)
        u, v = np.meshgrid(g, g)
        return lo + np.stack([u.ravel(), v.ravel()], axis=1) * (hi - lo)

    @property
    def extent(self) -> tuple[float, float]:
        lo, hi = self._box()
        return float(hi[0] - lo[0]), float(hi[1] - lo[1])

    @property
    def origin(self) -> tuple[float, float]:
        lo, _ = self._box()
        return float(lo[0]), float(lo[1])

    def signed_distance(self, points) -> np.ndarray:
        p = _points(points)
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
        if self.space == "axisymmetric":
            d = np.maximum(d, -p[:, 0])
        return d


MODELS = (Cylinder, Rectangle, Disc, Polygon, Csg)


def _examples(cls):
    """Instances the conformance kit runs (impactdem.testing.shape), typical sizes [m]."""
    mm = 1e-3
    table = {
        "cylinder": [Cylinder(radius=2 * mm, length=5 * mm)],
        "rectangle": [Rectangle(width=2 * mm, height=3 * mm, x0=-1 * mm)],
        "disc": [Disc(radius=2 * mm, center=(1 * mm, -1 * mm))],
        "polygon": [
            Polygon(vertices=((0, 0), (4 * mm, 0), (4 * mm, 3 * mm), (0, 3 * mm)),
                    holes=(((1 * mm, 1 * mm), (2 * mm, 1 * mm), (1.5 * mm, 2 * mm)),)),
            Polygon(vertices=((0, 0), (3 * mm, 0), (3 * mm, 1 * mm), (1 * mm, 1 * mm),
                              (1 * mm, 4 * mm), (0, 4 * mm)), space="axisymmetric"),
        ],
        "csg": [Csg(parts=({"shape": "rectangle", "width": 4 * mm, "height": 2 * mm},
                           {"shape": "disc", "center": [2 * mm, 1 * mm], "radius": 0.6 * mm,
                            "op": "difference"}))],
    }
    return table[cls.name]


for _cls in MODELS:
    _cls.conformance_examples = classmethod(_examples)
