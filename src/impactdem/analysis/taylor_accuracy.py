"""Taylor-bar observables that follow the deformation of the surface cells, and errors against a
Richardson-extrapolated reference (docs/validation.md §12).

The engine's ``max_radius_surface_m`` carries the outer cell edge with the ring's hoop stretch,
r_s = r (r0 + h)/r0 with h = sqrt(3)R/2: it assumes the radial stretch across the outer half cell
equals the hoop stretch. At a Taylor impact corner they differ (measured on the steel-like bar at
K = 16: hoop 1.53, F_rr 1.08), and r_s then overshoots the corner by ~0.8 % once the wall row
expands as it should. :func:`surface_radius_f` carries the edge with the element's own recovered
F instead: the outer material point X + (h, 0) goes to x + F (h, 0), r_s = r + F_rr h.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["surface_radius_f", "body_length", "radius_at_height", "fe_radius_at_height",
           "relative_error", "taylor_observables"]


def surface_radius_f(sim) -> float:
    """Largest radius of the outer cell edges carried by the recovered F: max(r + F_rr h) over the
    outer column, h = sqrt(3)R/2 the centre-to-edge distance of a cell [m]."""
    lat = sim.lattice
    outer = lat.faces["outer"]
    h = 0.5 * math.sqrt(3.0) * lat.section_radius
    x, F = sim.arrays["x"], sim.arrays["F"]
    return float(np.max(x[outer, 0] + F[outer, 0, 0] * h))


def body_length(sim) -> float:
    """Length of the body along z, end faces carried by F: max(z + F_zz c) - min(z - F_zz c), c
    the centre-to-end-face offset of the reference lattice [m]."""
    x, F = sim.arrays["x"], sim.arrays["F"]
    c = sim.lattice.surface_offset
    return float(np.max(x[:, 1] + F[:, 1, 1] * c) - np.min(x[:, 1] - F[:, 1, 1] * c))


def radius_at_height(sim, height: float) -> float:
    """Outer radius at ``height`` [m] above the impact face: the outer cell edges carried by F,
    (r + F_rr h, z + F_zr h), interpolated linearly in z; the face is min(z - F_zz c). A
    well-posed alternative to R_max where the corner radius grows with resolution (§12)."""
    lat = sim.lattice
    outer = lat.faces["outer"]
    h = 0.5 * math.sqrt(3.0) * lat.section_radius
    x, F = sim.arrays["x"], sim.arrays["F"]
    face = np.min(x[:, 1] - F[:, 1, 1] * lat.surface_offset)
    r = x[outer, 0] + F[outer, 0, 0] * h
    z = x[outer, 1] + F[outer, 1, 0] * h - face
    o = np.argsort(z)
    return float(np.interp(height, z[o], r[o]))


def fe_radius_at_height(result, height: float) -> float:
    """The same for a reference FE result: its outer node profile at ``height`` [m] above its
    lowest node."""
    z = result.profile_z - result.bottom_z_m
    o = np.argsort(z)
    return float(np.interp(height, z[o], result.profile_r[o]))


def taylor_observables(sim) -> dict:
    """The engine's observables plus ``max_radius_f_m`` and ``length_f_m`` (this module)."""
    out = dict(sim.observables())
    out["max_radius_f_m"] = surface_radius_f(sim)
    out["length_f_m"] = body_length(sim)
    out["radius_at_0p5mm_m"] = radius_at_height(sim, 0.5e-3)
    return out


def relative_error(value: float, reference: float) -> float:
    """(value - reference)/reference."""
    return value / reference - 1.0
