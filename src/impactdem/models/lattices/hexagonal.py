"""Regular hexagonal lattice (6 neighbours, link length 2R), plane strain or axisymmetric rings.

Columns run along axis 1 (z or y) at a_k = (k + 1/2) sqrt(3) R, k = 0..K-1; even columns hold
elements at (2m+1) R, odd columns at 2m R (m = 0..M), so every link has length 2R and one link
direction is along axis 1 (docs/theory.md §1). The rectangles [a_k ± sqrt(3)R/2] x [b ± R] tile the
body exactly; the elements of odd columns that sit on an end face own half a cell. A ring element
has volume V = 2 pi r A_cell (Pappus), A_cell = 2 sqrt(3) R^2.

Shapes that do not fill their bounding box (disc, polygon, csg; ``fills_box`` False): the lattice
of the bounding box is built as above and only the elements whose centre lies inside the shape
(or on its boundary, within 1e-9 R) are kept, with the links between kept elements only. Their
cells keep the box lattice's areas (half cells on the box's bottom and top rows, surface offset
0 there, R elsewhere), except that an element whose centre lies on the boundary owns only the
inner half of its cell along each axis the boundary cuts (a quarter at a corner; surface offset
0 on a face normal to axis 1). The volumes then sum to the shape's area (x thickness, or
revolved) up to the boundary cells that the centre rule puts in or out: an error of order
perimeter x R that shrinks with R (tests/test_shapes.py). As for the rectangle, a flat top is
only met exactly when the height is a whole number of 2R steps or with ``fit_length``.

Faces (element index sets, for boundary conditions):

- ``bottom`` / ``top``: the lowest / highest element of every column (for non-box shapes, the
  lower / upper silhouette of the body);
- ``axis`` / ``outer`` (axisymmetric) or ``left`` / ``right`` (plane strain): every element of
  the first / last column (for non-box shapes the first / last column that has elements; in
  axisymmetry ``axis`` is called ``inner`` when that column is not the one next to the axis,
  i.e. when the body does not reach r = 0);
- ``boundary``: every element with fewer than 6 links (the whole surface, holes included).
"""

from __future__ import annotations

import math

import attrs
import numpy as np

from ...errors import SceneError
from ...interfaces import LatticeData, Model
from ...params import in_range, param


def _positive_or_none(inst, attribute, value):
    if value is not None and not (isinstance(value, int | float) and value > 0):
        from ...params import ParamError
        raise ParamError(attribute.name, value, "must be a number > 0")


@attrs.frozen
class Hexagonal(Model):
    """Regular hexagonal lattice; give ``elements_across`` or ``section_radius``."""

    kind = "lattice"
    name = "hexagonal"

    elements_across: int | None = param(
        None, units="1", doc="columns across the radius (cylinder), width (rectangle) or "
                  "bounding-box width (other shapes)",
        validator=_positive_or_none)
    section_radius: float | None = param(
        None, units="m", doc="element section radius R (link length 2R); overrides elements_across",
        validator=_positive_or_none)
    perturbation: float = param(
        0.0, units="1", doc="random jitter of centres as a fraction of R (breaks lattice symmetry)",
        validator=in_range(0.0, 0.3))
    seed: int = param(0, units="1", doc="random seed for the perturbation")
    fit_length: bool = param(False, doc="stretch the lattice along axis 1 (by at most 1/(2M)) so "
                             "the body length is exact instead of rounded to 2R steps; keeps "
                             "formulations whose stiffness comes from F exact, but makes pairwise "
                             "link laws slightly anisotropic")

    def section_radius_for(self, shape) -> float:
        _refuse_3d(shape)
        across, _ = shape.extent
        if self.section_radius is not None:
            return float(self.section_radius)
        if self.elements_across is None:
            raise SceneError("lattice", "give elements_across or section_radius")
        return across / (self.elements_across * math.sqrt(3.0))

    def build(self, shape) -> LatticeData:
        R = self.section_radius_for(shape)
        across, along = shape.extent
        K = max(1, int(round(across / (math.sqrt(3.0) * R))))
        M = max(1, int(round(along / (2.0 * R))))
        a0, b0 = shape.origin
        cols, rows = [], []
        for k in range(K):
            start = 1 if k % 2 == 0 else 0
            stop = 2 * M - 1 if k % 2 == 0 else 2 * M
            for zi in range(start, stop + 1, 2):
                cols.append(k)
                rows.append(zi)
        cols = np.asarray(cols, dtype=np.int64)
        rows = np.asarray(rows, dtype=np.int64)
        stretch = along / (2.0 * M * R) if self.fit_length else 1.0
        clip = not getattr(shape, "fills_box", True)
        if clip:  # keep the centres inside the shape
            centres = np.stack([a0 + (cols + 0.5) * math.sqrt(3.0) * R,
                                b0 + rows * R * stretch], axis=1)
            keep = shape.contains(centres, tol=1e-9 * R)
            if not keep.any():
                raise SceneError("lattice", "no element centre lies inside the body; use a "
                                 "finer lattice (smaller section_radius or more "
                                 "elements_across)")
            cols, rows = cols[keep], rows[keep]
        n = cols.size
        X = np.empty((n, 2))
        X[:, 0] = a0 + (cols + 0.5) * math.sqrt(3.0) * R
        X[:, 1] = b0 + rows * R * stretch
        index = {(int(c), int(z)): i for i, (c, z) in enumerate(zip(cols, rows, strict=True))}
        links = []
        for i, (c, z) in enumerate(zip(cols.tolist(), rows.tolist(), strict=True)):
            for dc, dz in ((0, 2), (1, 1), (1, -1)):
                j = index.get((c + dc, z + dz))
                if j is not None:
                    links.append((min(i, j), max(i, j)))
        links = np.asarray(sorted(links), dtype=np.int64).reshape(-1, 2)
        end = (rows == 0) | (rows == 2 * M)
        cell_area = np.full(n, 2.0 * math.sqrt(3.0) * R * R)
        cell_area[end] *= 0.5
        cell_area *= stretch
        surface_offset = np.where(end, 0.0, R * stretch)
        if clip:
            _halve_on_boundary(shape, X, end, cell_area, surface_offset, R, stretch)
        axisym = shape.space == "axisymmetric"
        thickness = getattr(shape, "thickness", 1.0)
        if self.perturbation > 0:
            rng = np.random.default_rng(self.seed)
            X += rng.uniform(-1, 1, X.shape) * self.perturbation * R
            if axisym:
                X[:, 0] = np.abs(X[:, 0])
        volume = cell_area * (2.0 * math.pi * X[:, 0] if axisym else thickness)
        c_lo, c_hi = (int(cols.min()), int(cols.max())) if clip else (0, K - 1)
        inner = "axis" if c_lo == 0 and a0 == 0.0 else "inner"
        faces = {
            "bottom": _column_ends(cols, rows, first=True),
            "top": _column_ends(cols, rows, first=False),
            (inner if axisym else "left"): np.flatnonzero(cols == c_lo),
            ("outer" if axisym else "right"): np.flatnonzero(cols == c_hi),
            "boundary": np.flatnonzero(np.bincount(links.ravel(), minlength=n) < 6),
        }
        return LatticeData(space=shape.space, positions=X, section_radius=R, volume=volume,
                           cell_area=cell_area, links=links, faces=faces,
                           surface_offset=surface_offset, thickness=thickness,
                           axis_names=("r", "z") if axisym else ("x", "y"))


def _refuse_3d(shape) -> None:
    if getattr(shape, "space", None) == "3d":
        raise SceneError("lattice.model", "the hexagonal lattice fills plane-strain and "
                         "axisymmetric bodies; a 3D body needs a 3D lattice",
                         value="hexagonal", allowed=["fcc"])


def _halve_on_boundary(shape, X, end, cell_area, surface_offset, R, stretch) -> None:
    """Elements whose centre lies on the shape's boundary (within 1e-9 R) own the half of the
    cell on the inside along each axis where the boundary cuts the cell through its centre
    (a quarter at a corner); on a face normal to axis 1 the surface offset is 0. Probes at
    half the cell's half-size on either side of the centre tell where the outside is."""
    tol = 1e-9 * R
    on = np.abs(shape.signed_distance(X)) <= tol
    if not on.any():
        return
    idx = np.flatnonzero(on)
    half = (math.sqrt(3.0) * R / 4.0, R * stretch / 2.0)
    for c in (0, 1):
        step = np.zeros(2)
        step[c] = half[c]
        out_hi = ~shape.contains(X[idx] + step, tol=tol)
        out_lo = ~shape.contains(X[idx] - step, tol=tol)
        cut = out_hi | out_lo
        if c == 1:
            cut &= ~end[idx]  # the box's end rows are half cells already
            surface_offset[idx[cut]] = 0.0
        cell_area[idx[cut]] *= 0.5


def _column_ends(cols, rows, *, first: bool) -> np.ndarray:
    """Index of the lowest (``first``) or highest element of every column."""
    out = []
    for c in np.unique(cols):
        idx = np.flatnonzero(cols == c)
        out.append(idx[np.argmin(rows[idx])] if first else idx[np.argmax(rows[idx])])
    return np.asarray(out, dtype=np.int64)
MODELS = (Hexagonal,)
