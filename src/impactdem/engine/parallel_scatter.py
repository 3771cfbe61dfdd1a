"""Race-free parallel version of the dE/dF force scatter (``models.links.scatter.scatter_dEdF``).

The scatter adds, for every element i, into f[i] and into the forces of its stencil elements
idx[ptr[i]:ptr[i+1]]: under ``prange`` over i two threads could add into one f[j] at once. Here
the rows run in the chunks and colours of a packed ``schedule.rows_schedule`` (chunks of one
colour touch disjoint elements), so every f[j] receives its contributions in one fixed order: the
result is bit-identical for any thread count and equal to the serial scatter to round-off (the
per-row order is the same; only the order between rows of different chunks changes).

Mode H's parallel variant (``models.links.mls_stress.element_stress_forces_parallel``) runs the
same loop with its stress fold-in fused into each row; this one is the plain scatter for other
link laws.
"""

from __future__ import annotations

from numba import njit, prange

from ..models.links.scatter import scatter_row
from .schedule import unpack_rows_schedule


# fastmath without nnan/ninf, as the serial scatter: NaN and Inf still reach the health check
@njit(fastmath={"nsz", "arcp", "contract", "reassoc"}, parallel=True)
def scatter_dEdF_scheduled(f, T, ptr, idx, grad, sign, rows):  # noqa: N802 (dE/dF)
    """f -= dE/du for E depending on u through F_i: T_i = dE/dF_i (in-plane 2x2 block); the
    same sums as ``scatter_dEdF``, in the race-free chunk colours of ``rows``
    (``schedule.pack_rows_schedule(ptr, idx)``, computed when the operator is built: computed on
    the spot it costs 2.4x the serial scatter)."""
    start, order, cptr = unpack_rows_schedule(rows)
    for col in range(cptr.shape[0] - 1):
        for q in prange(cptr[col], cptr[col + 1]):
            c = order[q]
            for i in range(start[c], start[c + 1]):
                scatter_row(f, T, ptr, idx, grad, sign, i)
