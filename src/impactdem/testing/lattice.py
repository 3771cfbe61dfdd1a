"""Conformance checks for lattices (kind ``lattice``) on the built-in body shapes.

Each check builds the lattice on a cylinder (axisymmetric rings) and a rectangle (plane strain)
at several resolutions (``RESOLUTIONS`` columns across). Checks (:func:`lattice_checks`):

- ``volume-sum``: with the lattice fitted to the body (``fit_length = true`` where the lattice
  has it), the cell volumes sum to the body's volume (pi R^2 L, or W H t) to ``VOLUME_TOL``, and
  the cell cross-section areas to the body's section area; without fitting, to within one cell
  layer at each end face;
- ``no-overlap``: on the regular (unfitted, unperturbed) lattice no two element disks of radius R
  overlap (centre distance >= 2R (1 - ``SPACING_TOL``)); on the fitted lattice every centre lies
  inside the body;
- ``links``: int64 pairs with i < j, no duplicates, lengths within 10 % of 2R (5 % fitting
  stretch plus margin);
- ``faces``: on the fitted lattice the end faces are where the body ends: z - c = base for the
  bottom face and z + c = base + L for the top face (c the centre-to-end-face offset), to
  ``VOLUME_TOL`` L;
- ``ring-volumes`` (axisymmetric): V = 2 pi r A_cell (Pappus) and r > 0;
- ``deterministic``: building twice gives identical arrays.

Tolerances: sums and positions are exact in exact arithmetic; 1e-12 relative covers round-off
of ~1e3 terms.
"""

from __future__ import annotations

import math

import attrs
import numpy as np

from ..models.shapes import Cylinder, Rectangle
from .checks import Check

RESOLUTIONS = (3, 6, 9)
VOLUME_TOL = 1e-12
SPACING_TOL = 1e-12


def shapes():
    return [Cylinder(radius=3.2e-3, length=32.4e-3, base=-1e-3),
            Rectangle(width=4e-3, height=9e-3, x0=1e-3, y0=-2e-3, thickness=0.5)]


def _variant(lattice, across: int, **fields):
    names = attrs.fields_dict(type(lattice))
    kw = {k: v for k, v in fields.items() if k in names}
    if "elements_across" in names:
        kw["elements_across"] = across
        if "section_radius" in names:
            kw["section_radius"] = None
    return attrs.evolve(lattice, **kw)


def _body(shape):
    w, h = shape.extent
    if shape.space == "axisymmetric":
        return math.pi * w * w * h, w * h
    return w * h * shape.thickness, w * h


def _builds(lattice, **fields):
    for shape in shapes():
        for K in RESOLUTIONS:
            yield shape, K, _variant(lattice, K, **fields).build(shape)


def check_volume_sum(lattice) -> None:
    fits = "fit_length" in attrs.fields_dict(type(lattice))
    for shape, K, lat in _builds(lattice, fit_length=True):
        vol, area = _body(shape)
        err = abs(lat.volume.sum() / vol - 1.0)
        if fits:
            assert err <= VOLUME_TOL, f"{shape.name}, K = {K}: sum of volumes off by {err:.3g}"
            a_err = abs(lat.cell_area.sum() / area - 1.0)
            assert a_err <= VOLUME_TOL, f"{shape.name}, K = {K}: section areas off by {a_err:.3g}"
        else:
            layer = 2.0 * 2.0 * lat.section_radius / shape.extent[1]
            assert err <= layer, f"{shape.name}, K = {K}: volumes off by {err:.3g} > one layer"


def check_no_overlap(lattice) -> None:
    for shape, K, lat in _builds(lattice, fit_length=False, perturbation=0.0):
        X, R = lat.positions, lat.section_radius
        d = np.linalg.norm(X[:, None, :] - X[None, :, :], axis=2)
        np.fill_diagonal(d, np.inf)
        assert d.min() >= 2 * R * (1 - SPACING_TOL), \
            f"{shape.name}, K = {K}: element disks overlap (centre distance {d.min() / R:.6f} R)"
    for shape, K, lat in _builds(lattice, fit_length=True, perturbation=0.0):
        X = lat.positions
        (w, h), (x0, y0) = shape.extent, shape.origin
        lo = np.array([0.0 if shape.space == "axisymmetric" else x0, y0])
        hi = np.array([w if shape.space == "axisymmetric" else x0 + w, y0 + h])
        eps = 1e-12 * max(w, h)
        assert np.all((X >= lo - eps) & (X <= hi + eps)), \
            f"{shape.name}, K = {K}: an element centre lies outside the body"


def check_links(lattice) -> None:
    for shape, K, lat in _builds(lattice):
        L = lat.links
        assert L.dtype == np.int64 and L.ndim == 2 and L.shape[1] == 2, "links must be (n, 2) int64"
        assert np.all(L[:, 0] < L[:, 1]), "links must have i < j"
        assert np.all((L >= 0) & (L < lat.n_elements)), "link index out of range"
        assert len({tuple(p) for p in L.tolist()}) == len(L), "duplicate links"
        X = lat.positions
        length = np.linalg.norm(X[L[:, 1]] - X[L[:, 0]], axis=1) / (2 * lat.section_radius)
        assert np.all(np.abs(length - 1.0) <= 0.1), \
            f"{shape.name}, K = {K}: link lengths {length.min():.3f}..{length.max():.3f} x 2R"


def check_faces(lattice) -> None:
    for shape, K, lat in _builds(lattice, fit_length=True):
        (_, h), (_, y0) = shape.extent, shape.origin
        z, c = lat.positions[:, 1], lat.surface_offset
        for face, end, sign in (("bottom", y0, -1.0), ("top", y0 + h, 1.0)):
            idx = lat.faces[face]
            assert idx.size > 0, f"empty face {face!r}"
            err = np.abs(z[idx] + sign * c[idx] - end).max() / h
            assert err <= VOLUME_TOL, f"{shape.name}, K = {K}: face {face!r} off the body end"


def check_ring_volumes(lattice) -> None:
    for _, K, lat in _builds(lattice):
        if not lat.axisymmetric:
            continue
        r = lat.positions[:, 0]
        assert np.all(r > 0), "a ring on the axis has no volume"
        err = np.abs(lat.volume / (2 * math.pi * r * lat.cell_area) - 1).max()
        assert err <= VOLUME_TOL, f"K = {K}: V != 2 pi r A_cell ({err:.3g})"


def check_deterministic(lattice) -> None:
    for shape in shapes():
        a, b = _variant(lattice, 6).build(shape), _variant(lattice, 6).build(shape)
        for name in ("positions", "volume", "cell_area", "links", "surface_offset"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), f"{name} differs"


def lattice_checks(lattice, **_):
    """The checks that apply to ``lattice`` (module docstring), as :class:`Check` records."""
    yield Check("volume-sum", check_volume_sum)
    yield Check("no-overlap", check_no_overlap)
    yield Check("links", check_links)
    yield Check("faces", check_faces)
    yield Check("ring-volumes", check_ring_volumes)
    yield Check("deterministic", check_deterministic)
