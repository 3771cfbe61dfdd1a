"""The virial stress of 3D surface cells, corrected for their incomplete link stars.

A cell on a curved surface (the side of a cylinder-3d, a sphere) has fewer than 12 links and a
clipped volume, so the virial sym(sum_l f_l (x) d_l) / (2 V_i) of its links is not the stress
of a uniform strain: under uniform axial compression of the alumina cylinder it read 0.18-1.0 of
the bulk's sigma_zz and a spurious tension of up to 0.09 E eps (validation §13.15), where the
weakest links broke first. Every cell whose virial response differs from the bulk's and whose
star sees all six strain components (the smallest singular value of its response at least
``RCOND`` of the largest) gets

    sigma_i = C_bulk C_i^-1 sigma_vir,i,

with C_i (6 x 6) the cell's virial response to the six unit strains (from the link law's
``affine_link_forces``) and C_bulk that of a full interior cell: for a uniform strain it then
reads the bulk's stress exactly. A cell halved by a planar face then drops the shear across the
face, as before (kernels3d.virial_stress3); cells whose stars cannot see every component (box
edges and corners: three to six half-weighted links) keep the mirror-completed star alone,
which is exact there for the states symmetric about the faces (docs/theory.md §11.7).
"""

from __future__ import annotations

import numpy as np

#: Relative cut-off of the pseudo-inverse of a surface cell's virial response.
RCOND = 1e-2

#: The six unit strains (xx, yy, zz, xy, yz, xz; symmetric tensors).
_UNIT = np.zeros((6, 3, 3))
for _k, (_a, _b) in enumerate(((0, 0), (1, 1), (2, 2), (0, 1), (1, 2), (0, 2))):
    _UNIT[_k, _a, _b] = _UNIT[_k, _b, _a] = 1.0


def virial_response(positions, links, volume, forces) -> np.ndarray:
    """(n, 6) virial stresses (xx, yy, zz, xy, yz, xz) of the link forces ``forces`` (force of
    link l on its first element) on the reference lattice, both ends alike."""
    d = positions[links[:, 1]] - positions[links[:, 0]]
    fd = 0.5 * (forces[:, :, None] * d[:, None, :] + d[:, :, None] * forces[:, None, :])
    s6 = fd[:, [0, 1, 2, 0, 1, 0], [0, 1, 2, 1, 2, 2]]
    out = np.zeros((positions.shape[0], 6))
    np.add.at(out, links[:, 0], s6)
    np.add.at(out, links[:, 1], s6)
    return out * (0.5 / volume)[:, None]


def surface_correction(ctx, affine_link_forces, halved) -> tuple[np.ndarray, np.ndarray, int]:
    """(T (n, 6, 6), use (n,) int64, cells corrected) for the virial kernel (module doc)."""
    lat = ctx.lattice
    X, links, V = lat.positions, lat.links, lat.volume
    n = lat.n_elements
    C = np.empty((n, 6, 6))
    for k in range(6):
        C[:, :, k] = virial_response(X, links, V, affine_link_forces(ctx, _UNIT[k]))
    star = np.bincount(links.ravel(), minlength=n)
    bulk = (star == 12) & (halved == 0)
    T = np.zeros((n, 6, 6))
    use = np.zeros(n, dtype=np.int64)
    if not bulk.any():
        return T, use, 0
    c_bulk = np.median(C[bulk], axis=0)
    scale = np.abs(c_bulk).max()
    # compared on the states symmetric about a cell's planar cuts (the shears across a cut
    # dropped, as stresses and as strains): a cell halved by planar faces alone (a box's face,
    # edge or corner) is exact there with the mirror rule and is left to it
    kept = np.ones((n, 6))
    for comp, mask in ((3, 3), (4, 6), (5, 5)):  # xy, yz, xz across x/y, y/z, x/z cuts
        kept[(halved & mask) != 0, comp] = 0.0
    sym = kept[:, :, None] * kept[:, None, :]
    differs = (np.abs(C - c_bulk) * sym).reshape(n, -1).max(axis=1) > 1e-9 * scale
    sv = np.linalg.svd(C, compute_uv=False)
    sel = differs & (sv[:, -1] >= RCOND * sv[:, 0])
    if sel.any():
        T[sel] = c_bulk @ np.linalg.inv(C[sel])
        use[sel] = 1
    return T, use, int(sel.sum())
