"""Linear gradient operators in CSR form and the kernel that applies them (docs/theory.md §4).

For element i with entries k = ptr[i]..ptr[i+1]-1, neighbour j = idx[k], weight vector
g_k = grad[k] and mirror sign s_k = sign[k] (+1; -1 for a mirror ghost of j across the axis, whose
displacement is (-u_r,j, u_z,j)), with S_k = diag(s_k, 1):

    grad_X u (X_i) = sum_k (S_k u_j - u_i) (x) g_k,     F_i = I + grad_X u (X_i)

(total Lagrangian: the g_ij are computed once in the reference configuration). In axisymmetry the
third diagonal component is the ring's own hoop stretch F_tt = r_i / r0_i.
"""

from __future__ import annotations

import numpy as np
from numba import njit


def neighbour_csr(n: int, links: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """CSR (ptr, idx) of the link neighbours of every element, sorted by neighbour index."""
    both = np.concatenate([links, links[:, ::-1]])
    order = np.lexsort((both[:, 1], both[:, 0]))
    both = both[order]
    counts = np.bincount(both[:, 0], minlength=n)
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=ptr[1:])
    return ptr, both[:, 1].astype(np.int64)


@njit(cache=True)
def apply_gradient(x, X, F, ptr, idx, grad, sign, params):
    """Write F (n, 3, 3) from positions x; params[0] > 0 in axisymmetry (phase ``strain``)."""
    axisymmetric = params[0] > 0.0
    n = x.shape[0]
    for i in range(n):
        uix = x[i, 0] - X[i, 0]
        uiy = x[i, 1] - X[i, 1]
        g00 = 0.0
        g01 = 0.0
        g10 = 0.0
        g11 = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            dux = sign[k] * (x[j, 0] - X[j, 0]) - uix
            duy = x[j, 1] - X[j, 1] - uiy
            g00 += dux * grad[k, 0]
            g01 += dux * grad[k, 1]
            g10 += duy * grad[k, 0]
            g11 += duy * grad[k, 1]
        F[i, 0, 0] = 1.0 + g00
        F[i, 0, 1] = g01
        F[i, 1, 0] = g10
        F[i, 1, 1] = 1.0 + g11
        F[i, 0, 2] = 0.0
        F[i, 1, 2] = 0.0
        F[i, 2, 0] = 0.0
        F[i, 2, 1] = 0.0
        F[i, 2, 2] = x[i, 0] / X[i, 0] if axisymmetric else 1.0
    return 0.0
