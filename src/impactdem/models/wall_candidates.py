"""The elements a wall may act on, found on the threads (docs/performance.md, "The walls on the
threads").

A wall acts on the few elements at the wall, but its serial kernel reads x (and F) of every
element to find them. In the parallel step that one-thread pass reads the other thread's half of
the arrays, which that thread has just written, and the next phase moves the lines back: the
host's two CPUs are 160 ns apart (docs/performance.md, "The host's two CPUs"). ``touching``
looks in fixed chunks of the element range, split between the threads like the other element
loops; the wall kernel then runs its serial body over the candidates in increasing order, so its
results are bit-identical to the serial kernel's for any thread count.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

#: Chunks of the element range: fixed, so the candidates do not depend on the thread count.
CHUNKS = 64


# Not cached on its own: compiled into the parallel step module (engine/codegen.py).
@njit(parallel=True)
def touching(x, offset, F, slip, axis, pos, sign):
    """Increasing indices of the elements the wall may act on: sign (pos - x_i,a) + c_i > 0 with
    c_i = offset_i max(F_i,aa, 0) when F has rows and offset_i > 0 (the deformed end offset,
    models/wall_end_offset.py), else c_i = offset_i; and, when slip has rows, every element with
    a nonzero friction history (it unloads on lift-off). The kernels re-test every candidate,
    so a candidate the wall does not touch costs time only."""
    n = x.shape[0]
    deformed = F.shape[0] > 0
    history = slip.shape[0] > 0
    hit = np.empty(n, dtype=np.int64)
    count = np.zeros(CHUNKS, dtype=np.int64)
    for c in prange(CHUNKS):
        lo = c * n // CHUNKS
        k = lo
        for i in range(lo, (c + 1) * n // CHUNKS):
            reach = offset[i]
            if deformed and reach > 0.0:
                reach *= max(F[i, axis, axis], 0.0)
            near = sign * (pos - x[i, axis]) + reach > 0.0
            if history:
                for s in range(slip.shape[1]):
                    near = near or slip[i, s] != 0.0
            if near:
                hit[k] = i
                k += 1
        count[c] = k - lo
    m = 0
    for c in range(CHUNKS):  # compact in chunk order: increasing indices
        lo = c * n // CHUNKS
        for q in range(lo, lo + count[c]):
            hit[m] = hit[q]
            m += 1
    return hit[:m]


@njit
def no_deformation(x):
    """The ``F`` of :func:`touching` for a wall whose offset is rigid (no rows)."""
    return np.zeros((0, x.shape[1], x.shape[1]))


@njit
def no_history():
    """The ``slip`` of :func:`touching` for a wall without friction (no rows)."""
    return np.zeros((0, 1))
