"""Energy-consistent scatter of per-element dE/dF through the strain-recovery operator."""

import numpy as np
from numba import njit


@njit(inline="always")
def scatter_row(f, T, ptr, idx, grad, sign, i):
    """Row i of :func:`scatter_dEdF` (shared with the race-free parallel scatter,
    engine/parallel_scatter.py, so both add the same terms in the same order). Unsigned indices:
    no negative-index wraparound per access (docs/performance.md, "Unsigned indices")."""
    one = np.uint64(1)
    ui = np.uint64(i)
    t00 = T[ui, 0, 0]
    t01 = T[ui, 0, 1]
    t10 = T[ui, 1, 0]
    t11 = T[ui, 1, 1]
    sx = 0.0
    sy = 0.0
    for k in range(np.uint64(ptr[ui]), np.uint64(ptr[ui + one])):
        j = np.uint64(idx[k])
        gx = t00 * grad[k, 0] + t01 * grad[k, 1]
        gy = t10 * grad[k, 0] + t11 * grad[k, 1]
        f[j, 0] -= sign[k] * gx
        f[j, 1] -= gy
        sx += gx
        sy += gy
    f[ui, 0] += sx
    f[ui, 1] += sy


# fastmath without nnan/ninf: NaN and Inf still reach the health check (7 % faster, measured)
@njit(cache=True, fastmath={"nsz", "arcp", "contract", "reassoc"})
def scatter_dEdF(f, T, ptr, idx, grad, sign):
    """f -= dE/du for E depending on u through F_i: T_i = dE/dF_i (in-plane 2x2 block).

    With grad u_i = sum_k (S_k u_j - u_i) (x) g_k: f_j -= S_k T_i g_k, f_i += sum_k T_i g_k.
    """
    for i in range(f.shape[0]):
        scatter_row(f, T, ptr, idx, grad, sign, i)
