"""Race-free parallel version of the dE/dF force scatter (``models.links.scatter.scatter_dEdF``).

The scatter adds, for every element i, into f[i] and into the forces of its stencil elements
idx[ptr[i]:ptr[i+1]]: under ``prange`` over i two threads could add into one f[j] at once. Here
the rows run in the chunks and colours of ``schedule.rows_schedule`` (chunks of one colour touch
disjoint elements), so every f[j] receives its contributions in one fixed order: the result is
bit-identical for any thread count and equal to the serial scatter to round-off (the per-row
order is the same; only the order between rows of different chunks changes).

Not wired into a link law yet (models/links/* belong to another session): Mode H would call it
from a ``element_stress_forces_parallel`` variant (docs/performance.md, "Threads and step cost").
"""

from __future__ import annotations

from numba import njit, prange

from ..models.links.scatter import scatter_row
from .schedule import rows_schedule


# fastmath without nnan/ninf, as the serial scatter: NaN and Inf still reach the health check
@njit(fastmath={"nsz", "arcp", "contract", "reassoc"}, parallel=True)
def scatter_dEdF_scheduled(f, T, ptr, idx, grad, sign, start, order, cptr):  # noqa: N802
    """f -= dE/du for E depending on u through F_i: T_i = dE/dF_i (in-plane 2x2 block); the
    same sums as ``scatter_dEdF``, in the race-free chunk colours of a precomputed
    ``rows_schedule(ptr, idx)`` (compute it when the operator is built or rebuilt)."""
    for col in range(cptr.shape[0] - 1):
        for q in prange(cptr[col], cptr[col + 1]):
            c = order[q]
            for i in range(start[c], start[c + 1]):
                scatter_row(f, T, ptr, idx, grad, sign, i)


@njit
def scatter_dEdF_parallel(f, T, ptr, idx, grad, sign):  # noqa: N802 (dE/dF)
    """``scatter_dEdF_scheduled`` with the schedule computed on the spot (one more pass over
    the stencil: measured 2.4x the serial scatter at 1 thread, so precompute it in a step)."""
    start, order, cptr, _ = rows_schedule(ptr, idx)
    scatter_dEdF_scheduled(f, T, ptr, idx, grad, sign, start, order, cptr)
