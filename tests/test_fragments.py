"""Fragments (issue 7, item 7): connected components of the intact links against a brute-force
flood fill, exact mass partition, and fragment properties from a synthetic run file."""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner
from hypothesis import given
from hypothesis import strategies as st

import impactdem
from impactdem.analysis.fragments import fragment_labels, fragments, size_distribution
from impactdem.cli import main


def flood_fill(n: int, links: np.ndarray, intact: np.ndarray) -> np.ndarray:
    """Brute force: breadth-first search over an adjacency list, labels in order of the first
    (smallest) unvisited element."""
    adj = [[] for _ in range(n)]
    for (i, j), ok in zip(links.tolist(), intact.tolist(), strict=True):
        if ok:
            adj[i].append(j)
            adj[j].append(i)
    label = np.full(n, -1, dtype=np.int64)
    nxt = 0
    for s in range(n):
        if label[s] >= 0:
            continue
        label[s] = nxt
        queue = deque([s])
        while queue:
            u = queue.popleft()
            for w in adj[u]:
                if label[w] < 0:
                    label[w] = nxt
                    queue.append(w)
        nxt += 1
    return label


@st.composite
def random_graphs(draw):
    n = draw(st.integers(1, 40))
    m = draw(st.integers(0, 3 * n))
    pairs = draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)),
                          min_size=m, max_size=m))
    links = np.array([(min(a, b), max(a, b)) for a, b in pairs], dtype=np.int64).reshape(-1, 2)
    intact = np.array(draw(st.lists(st.booleans(), min_size=m, max_size=m)), dtype=bool)
    return n, links, intact


@st.composite
def random_lattices(draw):
    """A triangular lattice (rows x cols, links right, up, up-right) with a random link mask and
    a random element numbering."""
    rows, cols = draw(st.integers(1, 8)), draw(st.integers(1, 8))
    n = rows * cols
    perm = np.array(draw(st.permutations(list(range(n)))), dtype=np.int64)
    links = []
    for r in range(rows):
        for c in range(cols):
            i = r * cols + c
            for dr, dc in ((0, 1), (1, 0), (1, 1)):
                if r + dr < rows and c + dc < cols:
                    links.append((i, (r + dr) * cols + c + dc))
    links = perm[np.array(links, dtype=np.int64).reshape(-1, 2)]
    links = np.sort(links, axis=1)
    p = draw(st.floats(0.0, 1.0))
    seed = draw(st.integers(0, 2**31 - 1))
    intact = np.random.default_rng(seed).random(links.shape[0]) < p
    return n, links, intact


def _check_against_flood_fill(n, links, intact):
    got = fragment_labels(n, links, intact)
    want = flood_fill(n, links, intact)
    assert got.dtype == np.int64 and got.shape == (n,)
    np.testing.assert_array_equal(got, want)
    # every intact link joins one fragment; numbering by smallest element index
    assert np.all(got[links[intact, 0]] == got[links[intact, 1]])
    _, first = np.unique(got, return_index=True)
    assert np.all(np.diff(first) > 0)


@given(random_graphs())
def test_labels_match_flood_fill_on_random_graphs(g):
    _check_against_flood_fill(*g)


@given(random_lattices())
def test_labels_match_flood_fill_on_random_lattices(g):
    _check_against_flood_fill(*g)


def test_labels_do_not_depend_on_link_order():
    rng = np.random.default_rng(3)
    n = 200
    links = np.sort(rng.integers(0, n, (300, 2)), axis=1)
    intact = rng.random(300) < 0.6
    perm = rng.permutation(300)
    np.testing.assert_array_equal(fragment_labels(n, links, intact),
                                  fragment_labels(n, links[perm][:, ::-1], intact[perm]))


def test_labels_refuse_bad_input():
    with pytest.raises(ValueError, match="entries for"):
        fragment_labels(3, np.array([[0, 1]]), np.array([True, False]))
    with pytest.raises(ValueError, match=r"\[0, 3\)"):
        fragment_labels(3, np.array([[0, 3]]), np.array([True]))


def _run_dataset(x, v, mass, volume, links, break_time, times, space="plane-strain",
                 X=None, **attrs):
    n = x.shape[-2]
    ds = xr.Dataset(
        {"position": (("time", "element", "axis"), x),
         "velocity": (("time", "element", "axis"), v),
         "mass": ("element", mass), "volume": ("element", volume),
         "reference_position": (("element", "axis"), x[0] if X is None else X),
         "link_elements": (("link", "pair"), links)},
        coords={"time": times, "axis": ["r", "z"] if space == "axisymmetric" else ["x", "y"]},
        attrs={"space": space, **attrs})
    if break_time is not None:
        ds["break_time"] = ("link", np.asarray(break_time, dtype=float))
    assert ds.sizes["element"] == n
    return ds


def _bar(space="plane-strain", **attrs):
    """Six elements in a row along x (r), linked in a chain; link (2, 3) breaks at 1 us. The two
    halves then move apart."""
    X = np.array([[1.0 + k, 2.0] for k in range(6)]) * 1e-3
    times = np.array([0.0, 1e-6, 2e-6])
    x = np.stack([X, X, X + np.array([[-1e-6, 0]] * 3 + [[2e-6, 0]] * 3)])
    v = np.zeros_like(x)
    v[2, :3] = [-1.0, 0.5]
    v[2, 3:] = [2.0, -0.25]
    v[2, 1] = [-3.0, 0.5]  # a spread inside the left piece, to test mass weighting
    mass = np.array([1.0, 2.0, 1.0, 3.0, 1.0, 1.0])
    volume = mass / 8000.0
    links = np.array([[0, 1], [1, 2], [2, 3], [3, 4], [4, 5]], dtype=np.int64)
    bt = [np.nan, np.nan, 1e-6, np.nan, 3e-6]  # (4, 5) breaks after the last frame
    return _run_dataset(x, v, mass, volume, links, bt, times, space=space, X=X, **attrs)


def test_synthetic_run_cut_in_two(tmp_path):
    path = tmp_path / "run.nc"
    _bar(thickness=0.5).to_netcdf(path)
    ds = impactdem.open_run(path)
    whole = impactdem.fragments(ds, time=0)
    assert whole.sizes["fragment"] == 1
    # a link is intact at t only when break_time > t: at t = break_time it is broken
    assert impactdem.fragments(ds, time=1).sizes["fragment"] == 2
    fr = impactdem.fragments(ds)  # last frame, t = 2 us
    assert fr.sizes["fragment"] == 2
    np.testing.assert_array_equal(fr["label"].values, [0, 0, 0, 1, 1, 1])
    np.testing.assert_array_equal(fr["mass"].values, [4.0, 5.0])
    np.testing.assert_array_equal(fr["elements"].values, [3, 3])
    x = ds.position.values[-1]
    m = ds.mass.values
    for f, sl in ((0, slice(0, 3)), (1, slice(3, 6))):
        c = (m[sl, None] * x[sl]).sum(0) / m[sl].sum()
        np.testing.assert_allclose(fr["centroid"].values[f], c, rtol=1e-14)
    np.testing.assert_allclose(fr["velocity"].values[0], [(-1 - 6 - 1) / 4, 0.5], rtol=1e-14)
    np.testing.assert_allclose(fr["velocity"].values[1], [2.0, -0.25], rtol=1e-14)
    # momentum of the fragments = momentum of the body
    p_body = (m[:, None] * ds.velocity.values[-1]).sum(0)
    p_frag = (fr["mass"].values[:, None] * fr["velocity"].values).sum(0)
    np.testing.assert_allclose(p_frag, p_body, rtol=1e-14)
    # plane strain: A = V / thickness, size = sqrt(4A/pi)
    area = fr["volume"].values / 0.5
    np.testing.assert_allclose(fr["section_area"].values, area, rtol=1e-14)
    np.testing.assert_allclose(fr["size"].values, np.sqrt(4 * area / math.pi), rtol=1e-14)
    assert list(fr["centroid"].dims) == ["fragment", "axis"]
    assert fr["mass"].attrs["units"] == "kg"


def test_axisymmetric_sizes():
    fr = fragments(_bar(space="axisymmetric"))
    V = fr["volume"].values
    np.testing.assert_allclose(fr["size"].values, (6 * V / math.pi) ** (1 / 3), rtol=1e-14)
    X = np.array([1.0 + k for k in range(6)]) * 1e-3
    cell = (np.array([1.0, 2.0, 1.0, 3.0, 1.0, 1.0]) / 8000.0) / (2 * math.pi * X)
    np.testing.assert_allclose(fr["section_area"].values, [cell[:3].sum(), cell[3:].sum()],
                               rtol=1e-14)
    np.testing.assert_allclose(fr["section_size"].values,
                               np.sqrt(4 * fr["section_area"].values / math.pi), rtol=1e-14)


def test_no_break_time_means_one_body():
    ds = _bar().drop_vars("break_time")
    assert fragments(ds).sizes["fragment"] == 1


@given(random_graphs(), st.integers(0, 2**31 - 1))
def test_masses_sum_to_body_mass_exactly(g, seed):
    """Dyadic masses (k / 2^20) add without rounding in float64, so any partition that puts
    every element in exactly one fragment must sum to the body mass bit for bit."""
    n, links, intact = g
    rng = np.random.default_rng(seed)
    mass = rng.integers(1, 2**20, n) / 2.0**20
    x = rng.random((1, n, 2))
    bt = np.where(intact, np.nan, 0.0)
    ds = _run_dataset(x, np.zeros_like(x), mass, mass / 1000.0, links, bt, np.array([1.0]))
    fr = fragments(ds)
    assert fr["mass"].values.sum() == mass.sum()
    assert fr["elements"].values.sum() == n
    # real-valued masses: equal within summation rounding
    mass = rng.random(n) + 0.1
    ds["mass"] = ("element", mass)
    fr = fragments(ds)
    assert math.isclose(math.fsum(fr["mass"].values), math.fsum(mass), rel_tol=4 * n * 2**-53)


def test_time_index_out_of_range_is_refused():
    with pytest.raises(IndexError, match="allowed: -3 .. 2"):
        fragments(_bar(), time=3)


def test_missing_velocity_is_named():
    with pytest.raises(ValueError, match="'velocity'"):
        fragments(_bar().drop_vars("velocity"))


def test_size_distribution():
    s, n = size_distribution([1.0, 3.0, 2.0, 2.0, 0.5])
    np.testing.assert_array_equal(s, [3.0, 2.0, 2.0, 1.0, 0.5])
    np.testing.assert_array_equal(n, [1, 3, 3, 4, 5])
    s, n = size_distribution([])
    assert s.size == 0 and n.size == 0


def test_cli_fragments(tmp_path):
    path = tmp_path / "run.nc"
    _bar().to_netcdf(path)
    r = CliRunner().invoke(main, ["fragments", str(path)])
    assert r.exit_code == 0, r.output
    assert "fragments: 2" in r.output
    assert "relative difference 0" in r.output
    assert "N(>=s)" in r.output
    r = CliRunner().invoke(main, ["fragments", str(path), "--time", "0"])
    assert r.exit_code == 0 and "fragments: 1" in r.output
    r = CliRunner().invoke(main, ["fragments", str(path), "--time", "7"])
    assert r.exit_code == 2 and "out of range" in r.stderr
    bad = tmp_path / "bad.nc"
    bad.write_text("not netcdf")
    r = CliRunner().invoke(main, ["fragments", str(bad)])
    assert r.exit_code == 2 and "impactdem: error:" in r.stderr
