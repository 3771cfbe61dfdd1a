"""Regular hexagonal lattice (6 neighbours, link length 2R), plane strain or axisymmetric rings.

Columns run along axis 1 (z or y) at a_k = (k + 1/2) sqrt(3) R, k = 0..K-1; even columns hold
elements at (2m+1) R, odd columns at 2m R (m = 0..M), so every link has length 2R and one link
direction is along axis 1 (docs/theory.md §1). The rectangles [a_k ± sqrt(3)R/2] x [b ± R] tile the
body exactly; the elements of odd columns that sit on an end face own half a cell. A ring element
has volume V = 2 pi r A_cell (Pappus), A_cell = 2 sqrt(3) R^2.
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
        None, units="1", doc="columns across the radius (cylinder) or width (rectangle)",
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
        n = cols.size
        X = np.empty((n, 2))
        X[:, 0] = a0 + (cols + 0.5) * math.sqrt(3.0) * R
        stretch = along / (2.0 * M * R) if self.fit_length else 1.0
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
        axisym = shape.space == "axisymmetric"
        thickness = getattr(shape, "thickness", 1.0)
        if self.perturbation > 0:
            rng = np.random.default_rng(self.seed)
            X += rng.uniform(-1, 1, X.shape) * self.perturbation * R
            if axisym:
                X[:, 0] = np.abs(X[:, 0])
        volume = cell_area * (2.0 * math.pi * X[:, 0] if axisym else thickness)
        faces = {
            "bottom": _column_ends(cols, rows, first=True),
            "top": _column_ends(cols, rows, first=False),
            ("axis" if axisym else "left"): np.flatnonzero(cols == 0),
            ("outer" if axisym else "right"): np.flatnonzero(cols == K - 1),
        }
        return LatticeData(space=shape.space, positions=X, section_radius=R, volume=volume,
                           cell_area=cell_area, links=links, faces=faces,
                           surface_offset=surface_offset, thickness=thickness,
                           axis_names=("r", "z") if axisym else ("x", "y"))


def _column_ends(cols, rows, *, first: bool) -> np.ndarray:
    """Index of the lowest (``first``) or highest element of every column."""
    out = []
    for c in np.unique(cols):
        idx = np.flatnonzero(cols == c)
        out.append(idx[np.argmin(rows[idx])] if first else idx[np.argmax(rows[idx])])
    return np.asarray(out, dtype=np.int64)
MODELS = (Hexagonal,)
