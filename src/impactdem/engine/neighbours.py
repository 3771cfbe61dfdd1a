"""Contact neighbour search: cell lists with a skin (Verlet lists), for any spatial dimension.

Candidate pairs are all element pairs i < j closer than ``cutoff = contact_range + skin`` that
are not joined by an intact link (linked pairs interact through the link law, not contact).

Rebuild rule. The list built at positions ``x_ref`` holds every pair closer than
``contact_range + skin``. A pair missing from it was at least ``contact_range + skin`` apart;
if no element has moved more than ``skin / 2`` since, no pair has closed by more than ``skin``,
so no missing pair is yet within ``contact_range``. Hence: rebuild when
``max_displacement(x, x_ref) > skin / 2`` (:func:`needs_rebuild`), and whenever links break (a
newly broken link's pair must enter the list). The contact force kernel still tests the actual
distance of every candidate against ``contact_range``.

The search bins the points into cubic cells of edge ``h = cutoff`` and compares each point only
with the points of its own and the ``3^d - 1`` adjacent cells: O(n) work for bounded density,
never an all-pairs loop. While the bounding box needs at most ``4 n`` cells the bins are a
dense array (counting sort); beyond that (fragments flown far apart, a projectile far from its
target) only the occupied cells are kept, sorted by key and found by binary search, so memory
stays O(n) and the cost per point O(3^d log n), with the same cell edge (no slowdown from
coarser cells).

Per-pair state (the tangential spring of Coulomb friction) is carried from one list to the next
by :func:`remap_history`, a merge of the two lexicographically sorted pair lists.
"""

from __future__ import annotations

import numpy as np
from numba import njit

MAX_CELLS_PER_POINT = 4


@njit(cache=True)
def _excluded(i, j, excl_ptr, excl_idx):
    """Binary search for j in the sorted exclusion list of i."""
    lo = excl_ptr[i]
    hi = excl_ptr[i + 1]
    while lo < hi:
        mid = (lo + hi) // 2
        v = excl_idx[mid]
        if v < j:
            lo = mid + 1
        elif v > j:
            hi = mid
        else:
            return True
    return False


@njit(cache=True)
def _cell_grid(x, cutoff):
    """Cells of edge h = cutoff: counts per axis, strides, integer cell coordinates and the
    linear cell key of every point. The edge only grows (x 1.5 steps) if the keys would not
    fit in int64 (a bounding box over ~1e9 cutoffs in 3D)."""
    n, d = x.shape
    lo = np.empty(d)
    hi = np.empty(d)
    for c in range(d):
        lo[c] = x[0, c]
        hi[c] = x[0, c]
    for i in range(n):
        for c in range(d):
            if x[i, c] < lo[c]:
                lo[c] = x[i, c]
            if x[i, c] > hi[c]:
                hi[c] = x[i, c]
    h = cutoff
    while True:  # float arithmetic: no overflow while testing
        total = 1.0
        for c in range(d):
            total *= np.floor((hi[c] - lo[c]) / h) + 1.0
        if total < 2.0 ** 62:
            break
        h *= 1.5
    dims = np.empty(d, dtype=np.int64)
    for c in range(d):
        dims[c] = int((hi[c] - lo[c]) / h) + 1
    strides = np.empty(d, dtype=np.int64)
    s = 1
    for c in range(d - 1, -1, -1):
        strides[c] = s
        s *= dims[c]
    key = np.empty(n, dtype=np.int64)
    coords = np.empty((n, d), dtype=np.int64)
    for i in range(n):
        k = 0
        for c in range(d):
            q = int((x[i, c] - lo[c]) / h)
            if q >= dims[c]:
                q = dims[c] - 1
            coords[i, c] = q
            k += q * strides[c]
        key[i] = k
    return s, dims, strides, key, coords


@njit(cache=True)
def _find(ukeys, k):
    """Index of k in the sorted unique keys, or -1."""
    lo = 0
    hi = ukeys.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if ukeys[mid] < k:
            lo = mid + 1
        else:
            hi = mid
    if lo < ukeys.shape[0] and ukeys[lo] == k:
        return lo
    return -1


@njit(cache=True)
def _bins(n_cells, key, dense):
    """Points sorted by cell (by index within a cell) and the CSR start of every cell.

    Dense (at most ~4 n cells): a counting sort over all cells, looked up by key directly.
    Sparse (a bounding box mostly empty, e.g. fragments flown apart): a stable sort of the keys
    and the list of occupied cells, looked up by binary search; memory O(n) whatever the box.
    """
    n = key.shape[0]
    if dense:
        start = np.zeros(n_cells + 1, dtype=np.int64)
        for i in range(n):
            start[key[i] + 1] += 1
        for k in range(n_cells):
            start[k + 1] += start[k]
        fill = start[:-1].copy()
        order = np.empty(n, dtype=np.int64)
        for i in range(n):
            order[fill[key[i]]] = i
            fill[key[i]] += 1
        return order, start, np.empty(0, dtype=np.int64)
    order = np.argsort(key, kind="mergesort")
    sk = key[order]
    n_u = 1
    for p in range(1, n):
        if sk[p] != sk[p - 1]:
            n_u += 1
    ukeys = np.empty(n_u, dtype=np.int64)
    start = np.empty(n_u + 1, dtype=np.int64)
    u = 0
    ukeys[0] = sk[0]
    start[0] = 0
    for p in range(1, n):
        if sk[p] != sk[p - 1]:
            u += 1
            ukeys[u] = sk[p]
            start[u] = p
    start[n_u] = n
    return order, start, ukeys


@njit(cache=True)
def _candidate_pairs(x, cutoff, excl_ptr, excl_idx):
    n, d = x.shape
    if n < 2:
        return np.empty((0, 2), dtype=np.int64)
    n_cells, dims, strides, key, coords = _cell_grid(x, cutoff)
    dense = n_cells <= MAX_CELLS_PER_POINT * n + 8
    order, start, ukeys = _bins(n_cells, key, dense)
    n_off = 3 ** d
    cut2 = cutoff * cutoff
    cap = 4 * n + 16
    out = np.empty((cap, 2), dtype=np.int64)
    m = 0
    buf = np.empty(64, dtype=np.int64)
    for i in range(n):
        nb = 0
        for off in range(n_off):
            code = off
            k = 0
            inside = True
            for c in range(d):
                q = coords[i, c] + (code % 3) - 1
                code //= 3
                if q < 0 or q >= dims[c]:
                    inside = False
                    break
                k += q * strides[c]
            if not inside:
                continue
            if not dense:
                k = _find(ukeys, k)
                if k < 0:
                    continue
            for p in range(start[k], start[k + 1]):
                j = order[p]
                if j <= i:
                    continue
                r2 = 0.0
                for c in range(d):
                    dx = x[j, c] - x[i, c]
                    r2 += dx * dx
                if r2 < cut2 and not _excluded(i, j, excl_ptr, excl_idx):
                    if nb == buf.shape[0]:
                        grown = np.empty(2 * nb, dtype=np.int64)
                        grown[:nb] = buf
                        buf = grown
                    buf[nb] = j
                    nb += 1
        if nb == 0:
            continue
        buf[:nb].sort()
        if m + nb > out.shape[0]:
            grown2 = np.empty((2 * (m + nb), 2), dtype=np.int64)
            grown2[:m] = out[:m]
            out = grown2
        for q in range(nb):
            out[m, 0] = i
            out[m, 1] = buf[q]
            m += 1
    return out[:m].copy()


#: The compiled search without input checks, callable from other numba code (same arguments
#: and result as :func:`candidate_pairs`; x must be C-contiguous float64, the CSR int64).
candidate_pairs_nb = _candidate_pairs


def candidate_pairs(x: np.ndarray, cutoff: float, excl_ptr: np.ndarray,
                    excl_idx: np.ndarray) -> np.ndarray:
    """All pairs (i, j), i < j, with |x_i - x_j| < ``cutoff`` [m], except the excluded ones.

    ``x`` is (n, d) float64, d = 2 or 3 [m]. The exclusions are CSR lists: the sorted
    ``excl_idx[excl_ptr[i]:excl_ptr[i+1]]`` are the elements i is (intactly) linked to; only
    j > i is looked up in i's list, so a symmetric list (:func:`exclusion_csr`) or an upper one
    both work. Returns (m, 2) int64 sorted lexicographically (deterministic).
    """
    x = np.ascontiguousarray(x, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] not in (2, 3):
        raise ValueError(f"x must have shape (n, 2) or (n, 3), got {x.shape}")
    if not (np.isfinite(cutoff) and cutoff > 0):
        raise ValueError(f"cutoff must be a finite length > 0 [m], got {cutoff!r}")
    excl_ptr = np.ascontiguousarray(excl_ptr, dtype=np.int64)
    excl_idx = np.ascontiguousarray(excl_idx, dtype=np.int64)
    if excl_ptr.shape != (x.shape[0] + 1,):
        raise ValueError(f"excl_ptr must have shape ({x.shape[0] + 1},), got {excl_ptr.shape}")
    if x.shape[0] and not np.all(np.isfinite(x)):
        raise ValueError("x holds non-finite positions")
    return _candidate_pairs(x, float(cutoff), excl_ptr, excl_idx)


def exclusion_csr(n_elements: int, links: np.ndarray,
                  intact: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Symmetric CSR exclusion lists (ptr (n+1,), idx) from the intact links (all if
    ``intact`` is None), each row sorted."""
    links = np.asarray(links, dtype=np.int64).reshape(-1, 2)
    if intact is not None:
        links = links[np.asarray(intact, dtype=bool)]
    rows = np.concatenate([links[:, 0], links[:, 1]])
    cols = np.concatenate([links[:, 1], links[:, 0]])
    order = np.lexsort((cols, rows))
    rows, cols = rows[order], cols[order]
    ptr = np.zeros(n_elements + 1, dtype=np.int64)
    np.cumsum(np.bincount(rows, minlength=n_elements), out=ptr[1:])
    return ptr, cols.astype(np.int64)


@njit(cache=True)
def max_displacement(x, x_ref):
    """Largest |x_i - x_ref_i| [m] over the elements (0 for no elements)."""
    best = 0.0
    for i in range(x.shape[0]):
        r2 = 0.0
        for c in range(x.shape[1]):
            dx = x[i, c] - x_ref[i, c]
            r2 += dx * dx
        if r2 > best:
            best = r2
    return np.sqrt(best)


def needs_rebuild(x: np.ndarray, x_ref: np.ndarray, skin: float) -> bool:
    """True when some element moved more than ``skin / 2`` [m] since the list was built at
    ``x_ref`` (the rule of the module docstring)."""
    return bool(max_displacement(x, x_ref) > 0.5 * skin)


@njit(cache=True)
def _is_sorted(pairs):
    for k in range(1, pairs.shape[0]):
        a0, a1 = pairs[k - 1, 0], pairs[k - 1, 1]
        b0, b1 = pairs[k, 0], pairs[k, 1]
        if b0 < a0 or (b0 == a0 and b1 <= a1):
            return False
    return True


@njit(cache=True)
def _remap(old_pairs, old_hist, new_pairs, new_hist):
    a = 0
    m = old_pairs.shape[0]
    for b in range(new_pairs.shape[0]):
        i, j = new_pairs[b, 0], new_pairs[b, 1]
        while a < m and (old_pairs[a, 0] < i or (old_pairs[a, 0] == i and old_pairs[a, 1] < j)):
            a += 1
        if a < m and old_pairs[a, 0] == i and old_pairs[a, 1] == j:
            for c in range(old_hist.shape[1]):
                new_hist[b, c] = old_hist[a, c]


def remap_history(old_pairs: np.ndarray, old_hist: np.ndarray,
                  new_pairs: np.ndarray) -> np.ndarray:
    """Per-pair state (m, k) on ``old_pairs`` carried over to ``new_pairs`` (p, k): rows of
    pairs present in both keep their values, new pairs start at zero, vanished pairs are
    dropped. Both pair lists must be sorted lexicographically without repeats (as
    :func:`candidate_pairs` returns them); one merge pass, O(m + p). A 1-D ``old_hist`` (one
    value per pair) gives a 1-D result."""
    old_pairs = np.ascontiguousarray(old_pairs, dtype=np.int64).reshape(-1, 2)
    new_pairs = np.ascontiguousarray(new_pairs, dtype=np.int64).reshape(-1, 2)
    old_hist = np.ascontiguousarray(old_hist, dtype=np.float64)
    flat = old_hist.ndim == 1
    if flat:
        old_hist = old_hist.reshape(-1, 1)
    if old_hist.shape[0] != old_pairs.shape[0]:
        raise ValueError(f"old_hist has {old_hist.shape[0]} rows for {old_pairs.shape[0]} pairs")
    for name, p in (("old_pairs", old_pairs), ("new_pairs", new_pairs)):
        if not _is_sorted(p):
            raise ValueError(f"{name} must be sorted lexicographically without repeats")
    new_hist = np.zeros((new_pairs.shape[0], old_hist.shape[1]))
    _remap(old_pairs, old_hist, new_pairs, new_hist)
    return new_hist[:, 0] if flat else new_hist
