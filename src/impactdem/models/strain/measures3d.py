"""Strain measures of a full 3D deformation gradient F (n, 3, 3) for output (numpy).

Components ``COMPONENTS`` = xx, yy, zz, xy, yz, xz (tensor, not engineering, shears) of

- ``small``:          eps = sym(F) - I;
- ``green-lagrange``: E = (F^T F - I) / 2;
- ``hencky``:         h = ln(F F^T) / 2 (by the eigen-decomposition of F F^T).
"""

from __future__ import annotations

import numpy as np

COMPONENTS = ("xx", "yy", "zz", "xy", "yz", "xz")
_IDX = ((0, 0), (1, 1), (2, 2), (0, 1), (1, 2), (0, 2))


def strain3_from_F(F: np.ndarray, measure: str) -> np.ndarray:
    """(n, 6) components ``COMPONENTS`` of the chosen measure [1]."""
    F = np.asarray(F, dtype=np.float64)
    eye = np.eye(3)
    if measure == "small":
        T = 0.5 * (F + np.swapaxes(F, 1, 2)) - eye
    elif measure == "green-lagrange":
        T = 0.5 * (np.einsum("nka,nkb->nab", F, F) - eye)
    elif measure == "hencky":
        w, v = np.linalg.eigh(np.einsum("nak,nbk->nab", F, F))
        T = 0.5 * np.einsum("nak,nk,nbk->nab", v, np.log(w), v)
    else:
        raise ValueError(f"unknown strain measure {measure!r}")
    return np.stack([T[:, a, b] for a, b in _IDX], axis=1)
