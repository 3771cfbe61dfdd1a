"""Face-centred cubic lattice (12 neighbours, link length 2R) for 3D bodies (docs/theory.md §11).

The elements sit on the points (i, j, k) h of a cubic grid with i + j + k even, counted from the
lower corner of the body's bounding box, cube axes along x, y, z; h = sqrt(2) R is half the cubic
lattice constant, so the nearest-neighbour distance (the link length) is sqrt(2) h = 2R. The
Voronoi cell of an element is the rhombic dodecahedron |x| + |y|, |y| + |z|, |z| + |x| <= h, of
volume 2 h^3 = 4 sqrt(2) R^3; it reaches h along each cube axis.

Why FCC rather than HCP (both close-packed, 12 neighbours). The brief expected FCC's cubic
symmetry to make the response easier to make isotropic in the mean; checked, that is not so:
the orientation mean (Voigt average) of any 12 unit link directions with an isotropic second
moment is the same, and HCP's fourth moment is closer to isotropic than FCC's (relative
deviation from the isotropic tensor 0.10 for ideal HCP, 0.20 for FCC; sum (n.e)^4 over the
links ranges 2.29-2.67 for HCP, 2.00-2.67 for FCC, isotropic 2.4; tests/test_3d_lattice.py).
FCC is chosen because (1) the coordinate planes through lattice points are mirror planes of
the lattice and of its Voronoi cells, so a quarter bar cut by x = 0 and y = 0 is exactly the
mirror image of the whole bar, and a box is tiled exactly; (2) its points are a plain integer
grid; (3) cubic symmetry gives the pairwise links' elastic tensor in three closed-form
constants (docs/theory.md §11.2). Formulations whose stress comes from the recovered F do not
inherit the lattice's anisotropy at all.

Cells: an element whose centre lies on the body's boundary owns the inner part of its cell:
one half for each coordinate direction along which one side of the centre (a probe h/2 away) is
outside and the other inside (a quarter on an edge, an eighth at a corner). A box whose sizes
are whole multiples of h is then tiled exactly (the planes through the centres are mirror planes
of the cells). Links that lie in such a boundary plane (both ends halved along the normal, same
coordinate) carry ``link_weight`` 1/2: the energy of a uniform strain in the box is then exactly
the volume times the continuum energy density, and a symmetry plane (both ends on it) makes the
model the exact half of the mirrored body. Curved surfaces (cylinder side, sphere) keep the
elements whose centre lies inside. With the centre rule alone (``clip_volume = false``) their
volumes sum to the body's up to a surface-layer error first order in h (-3 % for a cylinder at 8
steps across: a Taylor bar light by that much); by default (``clip_volume``) every cell near the
curved surface gets the volume of the body's points nearest to its centre (sampled), so the
cells partition the body, and ``fit_volume`` removes the remaining sampling error by scaling
the surface layer (tests/test_3d_lattice.py, docs/validation.md §13.1).

Faces: ``xmin`` ... ``zmax`` (elements at the smallest / largest coordinate; ``bottom`` = zmin,
``top`` = zmax), ``symmetry-x`` / ``-y`` / ``-z`` (elements on the shape's symmetry planes) and
``boundary`` (fewer than 12 links).
"""

from __future__ import annotations

import math

import attrs
import numpy as np

from ...errors import SceneError
from ...interfaces import LatticeData, Model
from ...params import param

#: Half of the 12 nearest-neighbour offsets (in units of h); the other half are their negatives.
OFFSETS = np.array([(1, 1, 0), (1, -1, 0), (1, 0, 1), (1, 0, -1), (0, 1, 1), (0, 1, -1)],
                   dtype=np.int64)
AXES = ("x", "y", "z")
#: Bounding-grid size up to which estimate_counts counts exactly (about 100 MB of index arrays).
EXACT_COUNT_POINTS = 4_000_000


@attrs.define
class LatticeData3D(LatticeData):
    """A 3D lattice: ``positions`` (n, 3), plus per-link weights and per-axis surface offsets."""

    link_weight: np.ndarray | None = None   # (n_links,) 1, or 1/2 for links in a boundary plane
    surface_offsets: np.ndarray | None = None  # (n, 3) centre -> planar face along x, y, z [m]
    spacing: float = 0.0                    # h [m]: half the cubic lattice constant

    @property
    def cell_volume(self) -> float:
        """Volume of a full cell, 2 h^3 [m^3]."""
        return 2.0 * self.spacing ** 3

    def link_ring_factor(self) -> np.ndarray:
        """The 2D links' out-of-plane measure has no meaning in 3D."""
        raise TypeError("a 3D lattice has no out-of-plane measure; 3D link laws use "
                        "link_weight")


def _positive_or_none(inst, attribute, value):
    if value is not None and not (isinstance(value, int | float) and value > 0):
        from ...params import ParamError
        raise ParamError(attribute.name, value, "must be a number > 0")


def _need_3d(shape) -> None:
    if getattr(shape, "space", None) != "3d":
        raise SceneError("lattice.model", "the fcc lattice fills 3D shapes (box, cylinder-3d, "
                         "sphere); use 'hexagonal' for a plane-strain or axisymmetric body",
                         value="fcc")


@attrs.frozen
class FCC(Model):
    """Face-centred cubic lattice for 3D shapes; give ``elements_across`` or
    ``section_radius``."""

    kind = "lattice"
    name = "fcc"
    #: fills 3D bodies (shapes3d.build_lattice asks)
    space_3d = True

    elements_across: int | None = param(
        None, units="1", doc="grid steps h across the shape's `across` length (the radius of a "
        "cylinder or sphere, lx of a box)", validator=_positive_or_none)
    section_radius: float | None = param(
        None, units="m", doc="element radius R (link length 2R, grid step h = sqrt(2) R); "
        "overrides elements_across", validator=_positive_or_none)

    fit_volume: bool = param(False, doc="scale the cells of the curved surface layer (elements "
                             "with fewer than 12 links off the planar faces) so that the volumes "
                             "sum to the body's: after clip_volume it removes the sampling error "
                             "(0.34 % at 4 steps across); with the centre rule alone it spreads "
                             "the stair-step deficit (-3 % at 8 steps) over the whole layer")

    clip_volume: bool = param(True, doc="give each cell near the curved surface the part of the "
                              "body nearest to its centre (its Voronoi cell clipped by the "
                              "surface, counted on a grid of h/8: 1024 points per full cell), so "
                              "the mass follows the surface (volume error 0.34 / 0.19 / 0.01 % "
                              "for a cylinder at 4 / 8 / 16 steps across, against -6.5 / -3.0 / "
                              "-1.2 % for the centre rule); fit_volume then makes the sum exact")

    def validate(self, scene) -> None:
        _need_3d(scene.shape)

    def spacing_for(self, shape) -> float:
        """Grid step h [m]."""
        if self.section_radius is not None:
            return math.sqrt(2.0) * float(self.section_radius)
        if self.elements_across is None:
            raise SceneError("lattice", "give elements_across or section_radius")
        return shape.across / self.elements_across

    def section_radius_for(self, shape) -> float:
        """R = h / sqrt(2) [m] (engine/estimate.py asks for it before building)."""
        return self.spacing_for(shape) / math.sqrt(2.0)

    def estimate_counts(self, shape) -> tuple[int, int]:
        """(elements, links) without building the cells: exact (the grid points and links
        counted) while the bounding grid has at most ``EXACT_COUNT_POINTS`` points, else
        volume / cell volume and 6 links per element (the bulk value)."""
        _need_3d(shape)
        h = self.spacing_for(shape)
        c = [max(1, int(round(e / h))) + 1 for e in shape.extent]
        if c[0] * c[1] * c[2] <= EXACT_COUNT_POINTS:
            grid, _, index, counts = _points(shape, h)
            return int(grid.shape[0]), int(_links(grid, index, counts).shape[0])
        n = max(1, int(round(shape.volume / (2.0 * h ** 3))))
        return n, 6 * n

    def build(self, shape, _drop: np.ndarray | None = None) -> LatticeData3D:
        _need_3d(shape)
        h = self.spacing_for(shape)
        tol = 1e-9 * h
        grid, X, index, counts = _points(shape, h, _drop)
        n = X.shape[0]
        links = _links(grid, index, counts)
        halved = _halved(shape, X, h, tol)
        volume = 2.0 * h ** 3 * 0.5 ** halved.sum(axis=1)
        same = np.abs(X[links[:, 0]] - X[links[:, 1]]) <= tol
        in_plane = halved[links[:, 0]] & halved[links[:, 1]] & same
        weight = 0.5 ** in_plane.sum(axis=1)
        if self.clip_volume and hasattr(shape, "curved_distance"):
            _clip_volume(volume, shape, X, h)
            empty = volume <= 0.0
            if empty.any():
                # a centre on the boundary at a degenerate point (e.g. where a sphere's pole
                # touches the end of a bore through it) owns none of the body: no element there
                return self.build(shape, grid[empty] if _drop is None
                                  else np.concatenate([_drop, grid[empty]]))
        if self.fit_volume and hasattr(shape, "volume"):
            _fit_volume(volume, links, halved, n, float(shape.volume))
        offsets = np.where(halved, 0.0, h)
        R = h / math.sqrt(2.0)
        faces = _faces(shape, X, links, n, tol)
        return LatticeData3D(space="3d", positions=X, section_radius=R, volume=volume,
                             cell_area=np.full(n, 2.0 * h * h), links=links, faces=faces,
                             surface_offset=offsets[:, 2].copy(), thickness=1.0,
                             axis_names=AXES, link_weight=weight, surface_offsets=offsets,
                             spacing=h)


def _points(shape, h: float, drop: np.ndarray | None = None):
    """(grid (n, 3) int, X (n, 3) [m], index grid, counts): the FCC points of the bounding
    box kept by the shape (centres inside within 1e-9 h), less the grid points ``drop``."""
    lo = np.asarray(shape.origin, float)
    counts = [max(1, int(round(e / h))) for e in shape.extent]
    grid = np.stack(np.meshgrid(*(np.arange(c + 1) for c in counts), indexing="ij"),
                    axis=-1).reshape(-1, 3)
    grid = grid[grid.sum(axis=1) % 2 == 0]
    X = lo + grid * h
    if not getattr(shape, "fills_box", False):
        keep = shape.contains(X, tol=1e-9 * h)
        if not keep.any():
            raise SceneError("lattice", "no element centre lies inside the body; use a "
                             "finer lattice (smaller section_radius or more "
                             "elements_across)")
        grid, X = grid[keep], X[keep]
    if drop is not None and len(drop):
        gone = np.zeros([c + 1 for c in counts], dtype=bool)
        gone[drop[:, 0], drop[:, 1], drop[:, 2]] = True
        keep = ~gone[grid[:, 0], grid[:, 1], grid[:, 2]]
        grid, X = grid[keep], X[keep]
    index = -np.ones([c + 1 for c in counts], dtype=np.int64)
    index[grid[:, 0], grid[:, 1], grid[:, 2]] = np.arange(X.shape[0])
    return grid, X, index, counts


def _fit_volume(volume, links, halved, n: int, target: float) -> None:
    """Scale (in place) the cells of the curved surface layer, the elements with fewer than
    12 links whose cell no planar face cuts, so that the volumes sum to ``target`` [m^3]."""
    layer = (np.bincount(links.ravel(), minlength=n) < 12) & ~halved.any(axis=1)
    held = float(volume[layer].sum())
    if held > 0.0:
        volume[layer] *= 1.0 + (target - float(volume.sum())) / held


#: Sub-grid steps per h of the clipped-cell sampling.
CLIP_SAMPLES = 8


def _clip_volume(volume, shape, X: np.ndarray, h: float, sub: int = CLIP_SAMPLES) -> None:
    """Set (in place) the volume of every element within 1.5 h of the curved surface to the
    volume of the body's points nearest to its centre, counted on the cell-centred grid of
    spacing h/sub aligned with the lattice; a sample equidistant from several centres (the
    grid puts whole planes of samples on the cell faces |x_a| + |x_b| = h) counts 1/k to each of
    the k. The grid is invariant under the lattice translations, so a cell without a missing
    neighbour gets exactly 2 h^3, and it is mirror-symmetric about the planes through lattice
    points, so a model cut by symmetry planes gets exactly its share of the whole body's cells.
    The elements resampled are all whose cell the surface cuts (a cell reaches h from its
    centre) and all whose nearest-point region grows into the place of a missing neighbour
    outside the surface (a neighbour lies 2R = 1.41 h away); deeper cells keep their exact
    volume. Planar faces clip the cells too (the samples lie inside the modelled body)."""
    from scipy.spatial import cKDTree

    depth = shape.curved_distance(X)
    near = np.flatnonzero(depth > -1.5 * h)
    if not near.size:
        return
    step = h / sub
    lo = X[near].min(axis=0) - h
    counts = np.maximum(1, np.ceil((X[near].max(axis=0) + h - lo) / step).astype(int))
    tree = cKDTree(X)
    acc = np.zeros(X.shape[0])
    axes = [lo[a] + (np.arange(counts[a]) + 0.5) * step for a in range(3)]
    gx, gy = np.meshgrid(axes[0], axes[1], indexing="ij")
    for z in axes[2]:  # one plane of samples at a time (memory)
        p = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)], axis=1)
        p = p[shape.contains(p) & (shape.curved_distance(p) > -2.5 * h)]
        if not p.size:
            continue
        d, owner = tree.query(p, k=6)
        tied = d <= d[:, :1] * (1.0 + 1e-9)
        share = np.broadcast_to((1.0 / tied.sum(axis=1))[:, None], tied.shape)
        acc += np.bincount(owner[tied], weights=share[tied], minlength=X.shape[0])
    volume[near] = acc[near] * step ** 3


def _links(grid: np.ndarray, index: np.ndarray, counts) -> np.ndarray:
    """(m, 2) int64 nearest-neighbour pairs i < j, sorted."""
    out = []
    upper = np.asarray(counts)
    for off in OFFSETS:
        g = grid + off
        ok = np.all((g >= 0) & (g <= upper), axis=1)
        i = np.flatnonzero(ok)
        j = index[g[ok, 0], g[ok, 1], g[ok, 2]]
        has = j >= 0
        out.append(np.stack([i[has], j[has]], axis=1))
    links = np.concatenate(out) if out else np.zeros((0, 2), np.int64)
    links = np.sort(links, axis=1)
    order = np.lexsort((links[:, 1], links[:, 0]))
    return np.ascontiguousarray(links[order], dtype=np.int64)


def _halved(shape, X: np.ndarray, h: float, tol: float) -> np.ndarray:
    """(n, 3) bool: the cell is cut through its centre normal to each axis: the centre lies on
    a planar face of the shape normal to that axis (``shape.planes()``), or on its curved
    surface (``shape.curved_distance``; without it, anywhere on the boundary) with exactly one
    of the probes X -+ h/2 e_a outside."""
    out = np.zeros(X.shape, dtype=bool)
    for a, c in getattr(shape, "planes", list)():
        out[:, a] |= np.abs(X[:, a] - c) <= tol
    curved = getattr(shape, "curved_distance", None)
    if curved is None and hasattr(shape, "planes"):
        return out
    on = np.abs(curved(X) if curved is not None else shape.signed_distance(X)) <= tol
    if not on.any():
        return out
    idx = np.flatnonzero(on)
    for a in range(3):
        step = np.zeros(3)
        step[a] = 0.5 * h
        hi = ~shape.contains(X[idx] + step, tol=tol)
        lo = ~shape.contains(X[idx] - step, tol=tol)
        out[idx, a] |= hi ^ lo
    return out


def _faces(shape, X, links, n, tol) -> dict[str, np.ndarray]:
    faces = {}
    for a, name in enumerate(AXES):
        c = X[:, a]
        faces[f"{name}min"] = np.flatnonzero(c <= c.min() + tol)
        faces[f"{name}max"] = np.flatnonzero(c >= c.max() - tol)
    faces["bottom"], faces["top"] = faces["zmin"], faces["zmax"]
    planes = getattr(shape, "symmetry_planes", dict)()
    for a, pos in planes.items():
        faces[f"symmetry-{a}"] = np.flatnonzero(np.abs(X[:, AXES.index(a)] - pos) <= tol)
    faces["boundary"] = np.flatnonzero(np.bincount(links.ravel(), minlength=n) < 12)
    return faces


def _no_2d_kit(cls):
    """The lattice conformance kit (impactdem.testing.lattice) builds on 2D shapes; the FCC
    lattice is checked in tests/test_3d_lattice.py instead."""
    return []


FCC.conformance_examples = classmethod(_no_2d_kit)
MODELS = (FCC,)
