"""Observables of a 3D Taylor bar (a cylinder along z on a wall normal to z), measured as the
axisymmetric reference FE measures them (docs/validation.md §13.8).

The FE's L_f is the length of the body (max z - min z of its nodes) and its R_max the largest
node radius: both are positions of *material points of the body's surface*. The lattice's
element centres lie inside the body, so each observable carries a surface point from its
element centre with the element's recovered F (the 2D convention of analysis/taylor_accuracy.py,
validation §12.3):

- length: end faces at x_z -+ c F_zz, c the centre-to-end-face offset (h for a full cell, 0 for
  an element on the end plane);
- ``R_max surf``: for the elements of the curved surface layer (fewer than 12 links, centre
  within one link length 2R of the cylinder surface) the reference surface point is the point
  of the cylinder r = R0 radially outside the centre, X + (R0 - r) e_r; it goes to
  x + (R0 - r) F e_r, and R_max surf is the largest radius of these points about the axis;
- ``R_max c+R``: the largest centre radius + R (the convention of the paper's table; at t = 0 it
  is R0 + R, not R0).

All lengths in m.
"""

from __future__ import annotations

import numpy as np


def body_length(sim, axis: int = 2) -> float:
    """max(x_a + c F_aa) - min(x_a - c F_aa) [m] (c the rigid offset where there is no F)."""
    x = sim.arrays["x"][:, axis]
    c = sim.lattice.surface_offsets[:, axis]
    F = sim.arrays.get("F")
    off = c * (F[:, axis, axis] if F is not None else 1.0)
    return float(np.max(x + off) - np.min(x - off))


def surface_layer(sim, radius: float, centre=(0.0, 0.0)) -> np.ndarray:
    """Elements of the curved surface layer of a cylinder of ``radius`` [m] about the z axis
    through ``centre`` (x, y) [m]: fewer than 12 links and reference centre radius above
    radius - 2R."""
    lat = sim.lattice
    X = lat.positions
    r = np.hypot(X[:, 0] - centre[0], X[:, 1] - centre[1])
    links = np.bincount(lat.links.ravel(), minlength=lat.n_elements)
    return np.flatnonzero((links < 12) & (r > radius - 2.0 * lat.section_radius))


def surface_points(sim, radius: float, centre=(0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """(elements, (m, 3) deformed positions [m]) of the reference cylinder surface points
    X + (R0 - r) e_r of the surface layer, carried by the recovered F."""
    el = surface_layer(sim, radius, centre)
    X = sim.lattice.positions[el]
    x = sim.arrays["x"][el]
    dxy = X[:, :2] - np.asarray(centre, float)
    r = np.hypot(dxy[:, 0], dxy[:, 1])
    d = np.zeros((el.size, 3))
    d[:, :2] = dxy * ((radius - r) / np.where(r > 0.0, r, 1.0))[:, None]
    F = sim.arrays.get("F")
    moved = np.einsum("kab,kb->ka", F[el], d) if F is not None else d
    return el, x + moved


def max_radius_surface(sim, radius: float, centre=(0.0, 0.0)) -> float:
    """R_max surf [m]: largest radius of the F-carried reference surface points."""
    _, p = surface_points(sim, radius, centre)
    return float(np.max(np.hypot(p[:, 0] - centre[0], p[:, 1] - centre[1])))


def max_radius_centre(sim, centre=(0.0, 0.0)) -> float:
    """R_max c+R [m]: largest element-centre radius + R."""
    x = sim.arrays["x"]
    return float(np.max(np.hypot(x[:, 0] - centre[0], x[:, 1] - centre[1]))
                 + sim.lattice.section_radius)


def observables(sim, radius: float, centre=(0.0, 0.0)) -> dict:
    """{length_m, max_radius_surface_m, max_radius_m} of a 3D Taylor bar."""
    return {"length_m": body_length(sim), "max_radius_surface_m":
            max_radius_surface(sim, radius, centre), "max_radius_m":
            max_radius_centre(sim, centre)}
