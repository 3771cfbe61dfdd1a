"""Contact neighbour search (issue 7, contact): cell-list candidate pairs against a brute-force
O(n^2) search in 2D and 3D with exclusions, the skin rebuild rule, and the history remap."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from impactdem.engine.neighbours import (
    candidate_pairs,
    exclusion_csr,
    max_displacement,
    needs_rebuild,
    remap_history,
)


def brute_force(x, cutoff, excluded: set) -> np.ndarray:
    n = x.shape[0]
    i, j = np.triu_indices(n, k=1)  # row-major: lexicographic order
    d2 = np.sum((x[i] - x[j]) ** 2, axis=1)
    keep = d2 < cutoff * cutoff
    out = [(a, b) for a, b in zip(i[keep].tolist(), j[keep].tolist(), strict=True)
           if (a, b) not in excluded]
    return np.array(out, dtype=np.int64).reshape(-1, 2)


@st.composite
def clouds(draw):
    d = draw(st.sampled_from([2, 3]))
    n = draw(st.integers(0, 120))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    # clustered or spread: box edge from 0.5 to 20 cutoffs; some exact duplicates
    box = draw(st.floats(0.5, 20.0))
    x = rng.random((n, d)) * box
    if n > 4 and draw(st.booleans()):
        x[: n // 4] = x[n // 4: 2 * (n // 4)]
    if n > 2 and draw(st.booleans()):  # one far outlier: the grid must stay small
        x[0] = 1e6
    cutoff = draw(st.floats(0.05, 3.0))
    # random exclusions among the close pairs and some far ones
    close = brute_force(x, cutoff, set())
    excl = set()
    for i, j in close.tolist():
        if rng.random() < 0.5:
            excl.add((i, j))
    for _ in range(min(n, 10)):
        i, j = sorted(rng.integers(0, max(n, 1), 2).tolist())
        if i != j:
            excl.add((i, j))
    return x, cutoff, excl


@given(clouds(), st.booleans())
def test_candidate_pairs_equal_brute_force(cloud, symmetric):
    x, cutoff, excl = cloud
    n = x.shape[0]
    links = np.array(sorted(excl), dtype=np.int64).reshape(-1, 2)
    if symmetric:
        ptr, idx = exclusion_csr(n, links)
    else:  # upper lists only (j > i), still sorted
        ptr = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(links[:, 0], minlength=n), out=ptr[1:])
        idx = links[:, 1].copy()
    got = candidate_pairs(x, cutoff, ptr, idx)
    want = brute_force(x, cutoff, excl)
    assert got.dtype == np.int64 and got.shape[1] == 2
    np.testing.assert_array_equal(got, want)  # same pairs, same (lexicographic) order


def test_hexagonal_lattice_links_excluded():
    """On a regular lattice of spacing 2R with cutoff 2R + skin (skin < (2 sqrt 3 - 2) R), the
    only candidates are the nearest neighbours; with all links intact there are none, with
    every link broken there are exactly the links."""
    R = 1e-3
    cols, rows = 20, 15
    pts = [((k + 0.5) * np.sqrt(3) * R, (2 * m + (k % 2)) * R)
           for k in range(cols) for m in range(rows)]
    x = np.array(pts)
    cutoff = 2 * R + 0.3 * R
    every = candidate_pairs(x, cutoff, np.zeros(x.shape[0] + 1, dtype=np.int64),
                            np.zeros(0, dtype=np.int64))
    d = np.linalg.norm(x[every[:, 0]] - x[every[:, 1]], axis=1)
    np.testing.assert_allclose(d, 2 * R, rtol=1e-12)
    interior = 3 * cols * rows - 2 * cols - 2 * rows  # ~3 links per element
    assert abs(every.shape[0] - interior) < 2 * (cols + rows)
    ptr, idx = exclusion_csr(x.shape[0], every)
    assert candidate_pairs(x, cutoff, ptr, idx).shape == (0, 2)
    half = np.arange(every.shape[0]) % 2 == 0
    ptr, idx = exclusion_csr(x.shape[0], every, intact=half)
    np.testing.assert_array_equal(candidate_pairs(x, cutoff, ptr, idx), every[~half])


def test_far_apart_bodies_use_sparse_cells():
    """Two clouds 1e6 cutoffs apart: the box would need ~1e12 cells, so only the occupied ones
    are kept (sorted keys); the pairs still equal the brute force, in 2D and 3D."""
    rng = np.random.default_rng(11)
    for d in (2, 3):
        a = rng.random((150, d))
        b = rng.random((150, d)) + 1e5
        x = np.concatenate([a, b])
        ptr, idx = np.zeros(x.shape[0] + 1, dtype=np.int64), np.zeros(0, dtype=np.int64)
        got = candidate_pairs(x, 0.1, ptr, idx)
        np.testing.assert_array_equal(got, brute_force(x, 0.1, set()))
        assert got.shape[0] > 50  # ~350 (2D), ~90 (3D) pairs expected


def test_rebuild_rule_catches_every_new_contact():
    """Move a random cloud in small random steps; rebuild only when the largest displacement
    exceeds skin/2. At every step, every pair within the contact range must be in the list."""
    rng = np.random.default_rng(7)
    n, contact, skin = 300, 0.05, 0.02
    x = rng.random((n, 2))
    v = rng.normal(size=(n, 2))
    empty_ptr, empty_idx = np.zeros(n + 1, dtype=np.int64), np.zeros(0, dtype=np.int64)
    x_ref = x.copy()
    pairs = candidate_pairs(x, contact + skin, empty_ptr, empty_idx)
    rebuilds = 0
    for _ in range(300):
        x = x + 1e-3 * v
        if needs_rebuild(x, x_ref, skin):
            x_ref = x.copy()
            pairs = candidate_pairs(x, contact + skin, empty_ptr, empty_idx)
            rebuilds += 1
        close = brute_force(x, contact, set())
        listed = {tuple(p) for p in pairs.tolist()}
        assert all(tuple(p) in listed for p in close.tolist())
    # max speed ~3.5 per unit: ~3.5e-3 per step, skin/2 = 1e-2 -> a rebuild every ~3 steps
    assert 30 < rebuilds < 300


def test_max_displacement():
    x_ref = np.zeros((3, 3))
    x = np.array([[0.0, 0, 0], [3.0, 4.0, 0.0], [1.0, 1.0, 1.0]])
    assert max_displacement(x, x_ref) == 5.0
    assert needs_rebuild(x, x_ref, skin=9.9) and not needs_rebuild(x, x_ref, skin=10.0)
    assert max_displacement(np.zeros((0, 2)), np.zeros((0, 2))) == 0.0


@given(st.integers(0, 2**31 - 1))
def test_remap_history_round_trips(seed):
    rng = np.random.default_rng(seed)
    n = 30
    universe = np.array([(i, j) for i in range(n) for j in range(i + 1, n)], dtype=np.int64)
    old = universe[rng.random(universe.shape[0]) < 0.2]
    new = universe[rng.random(universe.shape[0]) < 0.2]
    hist = rng.normal(size=(old.shape[0], 3))
    got = remap_history(old, hist, new)
    assert got.shape == (new.shape[0], 3)
    old_map = {tuple(p): h for p, h in zip(old.tolist(), hist, strict=True)}
    for p, h in zip(new.tolist(), got, strict=True):
        np.testing.assert_array_equal(h, old_map.get(tuple(p), np.zeros(3)))
    # there and back: the pairs kept in both lists keep their state exactly, the others are 0
    back = remap_history(new, got, old)
    kept = np.array([tuple(p) in {tuple(q) for q in new.tolist()} for p in old.tolist()],
                    dtype=bool)
    np.testing.assert_array_equal(back[kept], hist[kept])
    assert np.all(back[~kept] == 0.0)
    # identity; one value per pair stays 1-D
    np.testing.assert_array_equal(remap_history(old, hist, old), hist)
    flat = remap_history(old, hist[:, 0], new)
    assert flat.shape == (new.shape[0],)
    np.testing.assert_array_equal(flat, got[:, 0])


def test_remap_history_refuses_unsorted():
    with pytest.raises(ValueError, match="new_pairs must be sorted"):
        remap_history(np.array([[0, 1]]), np.zeros((1, 1)), np.array([[1, 2], [0, 1]]))
    with pytest.raises(ValueError, match="rows for"):
        remap_history(np.array([[0, 1]]), np.zeros((2, 1)), np.array([[0, 1]]))


def test_candidate_pairs_refuses_bad_input():
    ptr, idx = np.zeros(3, dtype=np.int64), np.zeros(0, dtype=np.int64)
    with pytest.raises(ValueError, match="cutoff"):
        candidate_pairs(np.zeros((2, 2)), 0.0, ptr, idx)
    with pytest.raises(ValueError, match=r"\(n, 2\) or \(n, 3\)"):
        candidate_pairs(np.zeros((2, 4)), 1.0, ptr, idx)
    with pytest.raises(ValueError, match="excl_ptr"):
        candidate_pairs(np.zeros((3, 2)), 1.0, ptr, idx)
