"""Race-free parallel schedules for loops that scatter into element arrays (docs/performance.md,
"Threads and step cost").

A loop over links (or over the rows of a CSR stencil) that adds into the arrays of the elements
it touches is cut into contiguous *chunks* of work. Each chunk touches the elements of an index
interval [lo, hi]; chunks whose intervals do not overlap touch disjoint elements, so they may run
at the same time. The chunks are coloured greedily (interval overlap = conflict) and the colours
run one after the other, the chunks of a colour in parallel (``prange``).

The chunking depends only on the link list (never on the thread count), and within a colour each
element belongs to at most one chunk, so every element receives its contributions in the same
order for any number of threads: forces are bit-identical for 1, 2, ... threads. A lattice whose
links are sorted by element and spatially coherent (every built-in lattice) needs two colours; an
unsorted list still runs correctly, with more colours (in the worst case one chunk at a time).
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: Chunks per loop at most: enough to balance 2-32 threads; fixed, so results do not depend on
#: the thread count.
MAX_CHUNKS = 64
#: Fewest items (links, stencil rows) per chunk: the per-chunk overhead stays small.
MIN_CHUNK = 256
#: Links per chunk, in index bandwidths w = max |j - i|: chunks c and c + 2 are disjoint (two
#: colours) when chunk c + 1 spans more than w elements, i.e. with up to 4 links per element (the
#: hexagonal lattice has 3); denser lattices get a third colour, still race-free.
LINK_BANDWIDTHS = 4
#: Rows per chunk of a CSR scatter, in bandwidths: a row chunk touches w on either side, so chunk
#: c + 1 must span more than 2 w rows.
ROW_BANDWIDTHS = 3


@njit(cache=True)
def _colour(lo, hi):
    """Greedy interval colouring: (order of chunks grouped by colour, colour pointers)."""
    C = lo.shape[0]
    colour = np.zeros(C, dtype=np.int64)
    ncol = 0
    for c in range(C):
        used = np.zeros(C + 1, dtype=np.uint8)
        for b in range(c):
            if lo[c] <= hi[b] and lo[b] <= hi[c]:
                used[colour[b]] = 1
        k = 0
        while used[k]:
            k += 1
        colour[c] = k
        ncol = max(ncol, k + 1)
    cptr = np.zeros(ncol + 1, dtype=np.int64)
    for c in range(C):
        cptr[colour[c] + 1] += 1
    for k in range(ncol):
        cptr[k + 1] += cptr[k]
    order = np.empty(C, dtype=np.int64)
    fill = cptr[:-1].copy()
    for c in range(C):
        order[fill[colour[c]]] = c
        fill[colour[c]] += 1
    return order, cptr


@njit(cache=True)
def _n_chunks(m, w, factor):
    size = max(MIN_CHUNK, factor * w)
    C = max(1, min(MAX_CHUNKS, m // size))
    # a multiple of 4 (of 2 below 4): two colours of equal chunk counts split evenly on 2 threads
    return C - C % 4 if C >= 4 else C - C % 2 if C >= 2 else C


@njit(cache=True)
def link_schedule(links):
    """Schedule of a loop over the links (m, 2): (start (C+1), order (C), colour pointers,
    per-chunk energy (C)). Chunk c is links start[c]:start[c+1]; colour k is the chunks
    order[cptr[k]:cptr[k+1]], which touch disjoint elements."""
    m = links.shape[0]
    w = 0
    for l in range(m):
        w = max(w, abs(links[l, 1] - links[l, 0]))
    C = _n_chunks(m, w, LINK_BANDWIDTHS)
    start = np.empty(C + 1, dtype=np.int64)
    for c in range(C + 1):
        start[c] = (c * m) // C
    lo = np.empty(C, dtype=np.int64)
    hi = np.empty(C, dtype=np.int64)
    for c in range(C):
        a = np.iinfo(np.int64).max
        b = -1
        for l in range(start[c], start[c + 1]):
            a = min(a, links[l, 0], links[l, 1])
            b = max(b, links[l, 0], links[l, 1])
        lo[c] = a
        hi[c] = b
    order, cptr = _colour(lo, hi)
    return start, order, cptr, np.zeros(C)


@njit(cache=True)
def _row_intervals(ptr, idx, start):
    """(lo, hi) per chunk: the element interval the rows start[c]:start[c+1] touch (the rows
    themselves and their stencil elements)."""
    C = start.shape[0] - 1
    lo = np.empty(C, dtype=np.int64)
    hi = np.empty(C, dtype=np.int64)
    for c in range(C):
        a = np.iinfo(np.int64).max
        b = -1
        for i in range(start[c], start[c + 1]):
            a = min(a, i)
            b = max(b, i)
            for k in range(ptr[i], ptr[i + 1]):
                a = min(a, idx[k])
                b = max(b, idx[k])
        lo[c] = a
        hi[c] = b
    return lo, hi


@njit(cache=True)
def rows_schedule(ptr, idx):
    """Schedule of a loop over the rows i of a CSR stencil (ptr, idx) that adds into element i and
    its stencil elements idx[ptr[i]:ptr[i+1]]; same layout as ``link_schedule`` with chunks of
    rows of about equal numbers of entries."""
    n = ptr.shape[0] - 1
    nnz = ptr[n]
    w = 0
    for i in range(n):
        for k in range(ptr[i], ptr[i + 1]):
            w = max(w, abs(idx[k] - i))
    C = _n_chunks(max(n, 1), w, ROW_BANDWIDTHS)
    start = np.empty(C + 1, dtype=np.int64)
    start[0] = 0
    r = 0
    for c in range(1, C):  # equal entries per chunk
        target = (c * nnz) // C
        while r < n and ptr[r] < target:
            r += 1
        start[c] = max(r, start[c - 1])
    start[C] = n
    lo, hi = _row_intervals(ptr, idx, start)
    order, cptr = _colour(lo, hi)
    return start, order, cptr, np.zeros(C)


#: A row schedule packed into one int64 array of fixed length (``pack_rows_schedule``), so that
#: it can live in a scene's arrays and be rewritten in place when the operator is rebuilt:
#: [C, colours, start (C+1), order (C), colour pointers (colours+1)] at fixed offsets.
_START = 2
_ORDER = _START + MAX_CHUNKS + 1
_CPTR = _ORDER + MAX_CHUNKS
PACKED_LEN = _CPTR + MAX_CHUNKS + 1


@njit(cache=True)
def pack_rows_schedule(ptr, idx):
    """``rows_schedule(ptr, idx)`` packed (see ``PACKED_LEN``)."""
    start, order, cptr, _ = rows_schedule(ptr, idx)
    return _pack(start, order, cptr)


@njit(cache=True)
def pack_link_schedule(links):
    """``link_schedule(links)`` packed as a row schedule (unpack with ``unpack_rows_schedule``):
    for a kernel that loops over a fixed link list itself, outside the engine-written link
    loop (the failure checks' virial stress), made once at set-up."""
    start, order, cptr, _ = link_schedule(links)
    return _pack(start, order, cptr)


@njit(cache=True)
def _pack(start, order, cptr):
    C = order.shape[0]
    out = np.zeros(PACKED_LEN, dtype=np.int64)
    out[0] = C
    out[1] = cptr.shape[0] - 1
    out[_START:_START + C + 1] = start
    out[_ORDER:_ORDER + C] = order
    out[_CPTR:_CPTR + cptr.shape[0]] = cptr
    return out


@njit(cache=True)
def unpack_rows_schedule(packed):
    """(start, order, cptr) views of a packed row schedule."""
    C = packed[0]
    return (packed[_START:_START + C + 1], packed[_ORDER:_ORDER + C],
            packed[_CPTR:_CPTR + packed[1] + 1])


@njit(cache=True)
def rows_schedule_fits(packed, ptr, idx):
    """Whether a packed row schedule is still race-free for the stencil (ptr, idx): the chunks of
    every colour, over their rows as they are now, touch disjoint element intervals. True after
    any rebuild that only removes stencil entries (broken links)."""
    start, order, cptr = unpack_rows_schedule(packed)
    if start[start.shape[0] - 1] != ptr.shape[0] - 1:
        return False
    lo, hi = _row_intervals(ptr, idx, start)
    for col in range(cptr.shape[0] - 1):
        for q in range(cptr[col], cptr[col + 1]):
            for r in range(q + 1, cptr[col + 1]):
                a = order[q]
                b = order[r]
                if lo[a] <= hi[b] and lo[b] <= hi[a]:
                    return False
    return True


def check_schedule(start, order, cptr, pairs_of_chunk) -> None:
    """Test helper: raise if two chunks of one colour share an element (``pairs_of_chunk(c)``
    returns the element indices chunk c touches)."""
    for k in range(cptr.size - 1):
        seen: set[int] = set()
        for c in order[cptr[k]:cptr[k + 1]]:
            touched = set(np.unique(pairs_of_chunk(int(c))).tolist())
            if seen & touched:
                raise AssertionError(f"colour {k}: chunk {c} shares elements with another chunk")
            seen |= touched
