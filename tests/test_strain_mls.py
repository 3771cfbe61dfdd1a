"""MLS / least-squares strain recovery: weights, visibility, fallback, axis, consistency, orders.

Tolerances are stated at each assertion with the reason.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from impactdem.interfaces import LatticeData
from impactdem.models.strain.least_squares import LeastSquares
from impactdem.models.strain.measures import strain_from_F
from impactdem.models.strain.mls import MLS, weight_function
from impactdem.models.strain.operator import (
    FLAG_DEGRADED,
    FLAG_NONE,
    gradient,
    gradient_operator,
    recover,
    visible_neighbours,
)
from impactdem.testing.strain import (
    _fields,
    build_lattice,
    check_fallback,
    check_radial_expansion,
    convergence_study,
    integration_residual,
    setup_of,
)


def strain_from_F_reference(F, measure):
    """Plain numpy reference (general 3x3 F, eigen-decomposition for Hencky)."""
    if measure == "small":
        E = 0.5 * (F + np.swapaxes(F, 1, 2)) - np.eye(3)
    elif measure == "green-lagrange":
        E = 0.5 * (np.einsum("nki,nkj->nij", F, F) - np.eye(3))
    else:
        w, q = np.linalg.eigh(np.einsum("nik,njk->nij", F, F))
        E = 0.5 * np.einsum("nik,nk,njk->nij", q, np.log(w), q)
    return np.stack([E[:, 0, 0], E[:, 1, 1], E[:, 0, 1], E[:, 2, 2]], axis=1)


def test_registered(registry):
    assert registry.get("strain_recovery", "mls").cls is MLS
    assert registry.get("strain_recovery", "least-squares").cls is LeastSquares


@pytest.mark.parametrize("kind", ["cubic-spline", "quartic-spline", "gaussian"])
def test_weight_functions(kind):
    """w(1) = 0, w decreasing, dw/dq matches a central difference (1e-6 relative)."""
    q = np.linspace(0.01, 0.99, 50)
    w, dw = weight_function(q, kind)
    assert weight_function(np.array([1.0]), kind)[0][0] == 0.0
    assert np.all(np.diff(w) < 0)
    h = 1e-6
    fd = (weight_function(q + h, kind)[0] - weight_function(q - h, kind)[0]) / (2 * h)
    assert np.allclose(dw, fd, rtol=1e-6, atol=1e-8)


def test_cubic_spline_values():
    w, _ = weight_function(np.array([0.0, 0.5, 1.0]), "cubic-spline")
    assert np.allclose(w, [2 / 3, 1 / 6, 0.0], atol=1e-15)


def _crack_lattice():
    """Plane-strain lattice with every link crossing the line y = y_c broken."""
    lat = build_lattice("plane-strain", 8, 1.5)
    X, links = lat.positions, lat.links
    y_c = np.median(np.unique(X[:, 1])) + 0.5 * lat.section_radius
    crosses = (X[links[:, 0], 1] - y_c) * (X[links[:, 1], 1] - y_c) < 0
    return lat, ~crosses, y_c


def test_crack_hides_far_side():
    """With the links across y_c broken, no stencil reaches across the crack (visibility)."""
    lat, intact, y_c = _crack_lattice()
    X = lat.positions
    ptr, idx, _ = visible_neighbours(X, lat.links, 2.0 * 2 * lat.section_radius, intact=intact)
    owner = np.repeat(np.arange(lat.n_elements), np.diff(ptr))
    assert np.all((X[owner, 1] > y_c) == (X[idx, 1] > y_c))
    ptr0, idx0, _ = visible_neighbours(X, lat.links, 2.0 * 2 * lat.section_radius)
    assert idx0.size > idx.size  # the intact lattice does see across


def test_update_after_breaking_matches_rebuild():
    """MLS.update recomputes only the affected rows and equals a full rebuild (1e-14)."""
    lat, intact, _ = _crack_lattice()
    m = MLS(basis="quadratic")
    op0 = m.operator(lat)
    broken = lat.links[~intact]
    op1 = m.update(lat, op0, intact, broken)
    ref = m.operator(lat, intact=intact)
    assert np.array_equal(op1.ptr, ref.ptr) and np.array_equal(op1.idx, ref.idx)
    assert np.allclose(op1.grad, ref.grad, rtol=0, atol=1e-14 / (2 * lat.section_radius))
    assert np.array_equal(op1.flag, ref.flag)
    changed = np.flatnonzero(np.diff(op0.ptr) != np.diff(op1.ptr))
    assert 0 < changed.size < lat.n_elements // 2


def test_update_mirror_axisymmetric():
    lat = build_lattice("axisymmetric", 6, 2.0, perturbation=0.1, seed=4)
    intact = np.ones(lat.n_links, dtype=bool)
    intact[[3, 10, 11]] = False
    m = MLS()
    op1 = m.update(lat, m.operator(lat), intact, lat.links[~intact])
    ref = m.operator(lat, intact=intact)
    assert np.array_equal(op1.idx, ref.idx) and np.array_equal(op1.sign, ref.sign)
    assert np.allclose(op1.grad, ref.grad, rtol=0, atol=1e-14 / (2 * lat.section_radius))


def test_mirror_ghosts_only_near_axis():
    """Ghosts (sign -1) appear only in rows whose support disk crosses r = 0."""
    lat = build_lattice("axisymmetric", 8, 2.0)
    m = MLS()
    op = m.operator(lat)
    owner = np.repeat(np.arange(lat.n_elements), np.diff(op.ptr))
    r = lat.positions[:, 0]
    assert np.all(r[owner[op.sign < 0]] < op.radius[owner[op.sign < 0]])
    assert np.any(op.sign < 0)
    assert np.all(MLS(axis="none").operator(lat).sign == 1.0)


@pytest.mark.parametrize("model", [LeastSquares(), LeastSquares(weighting="uniform"), MLS(),
                                   MLS(basis="quadratic"), MLS(axis="none"),
                                   MLS(ring_weight="mean", derivatives="diffuse")], ids=repr)
@pytest.mark.parametrize("pert", [0.0, 0.2])
def test_radial_expansion_axis_column(model, pert):
    """u_r = eps r: eps_rr = eps_tt = eps to 1e-10 at every element, the axis column included."""
    lat = build_lattice("axisymmetric", 7, 2.0, perturbation=pert, seed=2)
    check_radial_expansion(model, lat, 0.01)
    F = recover(model, lat, np.column_stack([0.01 * lat.positions[:, 0],
                                             np.zeros(lat.n_elements)]))
    axis = lat.faces["axis"]
    assert np.allclose(F[axis, 0, 0], F[axis, 2, 2], rtol=0, atol=1e-12)


@pytest.mark.parametrize("model", [LeastSquares(), MLS(), MLS(basis="quadratic",
                                                              derivatives="diffuse")], ids=repr)
@pytest.mark.parametrize("space", ["plane-strain", "axisymmetric"])
def test_fallback_regions(model, space):
    check_fallback(model, space=space)


def test_fallback_reported_in_derived():
    """Isolated and collinear elements are counted in Setup.derived; quadratic degrades."""
    lat = build_lattice("plane-strain", 2, 3.0)
    s = setup_of(MLS(basis="quadratic"), lat)
    assert s.derived["strain fits (requested/degraded/none)"] == (0, lat.n_elements, 0)
    col = build_lattice("plane-strain", 1, 3.0)
    s = setup_of(MLS(), col)
    assert s.derived["strain fits (requested/degraded/none)"] == (0, 0, col.n_elements)
    assert np.all(s.shared["strain.grad"] == 0.0)
    s = setup_of(LeastSquares(), col)
    assert np.all(s.shared["strain.flag"] == FLAG_NONE) and s.derived["flagged elements"] > 0


def test_few_neighbours_falls_back_quadratic_linear_none():
    """An element left with c + 4 neighbours (5 < m + 1 = 7 nodes) falls back from quadratic to
    linear (flag 1, affine field still exact to 1e-12); with only its 2 collinear neighbours
    along axis 1 it gets no fit (flag 2, zero weights)."""
    lat = build_lattice("plane-strain", 6, 2.0)
    X, links = lat.positions, lat.links
    c = int(np.argmin(np.sum((X - X.mean(axis=0)) ** 2, axis=1)))
    nb = np.setdiff1d(np.unique(links[np.any(links == c, axis=1)]), [c])
    vertical = nb[np.abs(X[nb, 0] - X[c, 0]) < 1e-12 * X[:, 0].max() + 1e-15]
    Hx = np.array([[0.1, 0.2], [-0.3, 0.05]])
    for subset, expected in ((nb[:4], FLAG_DEGRADED), (vertical, FLAG_NONE)):
        keep_nodes = np.append(subset, c)
        keep = np.isin(links[:, 0], keep_nodes) & np.isin(links[:, 1], keep_nodes)
        cut = LatticeData(**{**_fields(lat), "links": links[keep]})
        op = MLS(basis="quadratic").operator(cut)
        assert op.flag[c] == expected
        H = gradient(op.ptr, op.idx, op.grad, op.sign, X @ Hx.T)
        assert np.allclose(H[c], Hx if expected == FLAG_DEGRADED else 0.0, rtol=0, atol=1e-12)
    assert vertical.size == 2


def test_edge_support_enlarges_only_edges():
    lat = build_lattice("plane-strain", 10, 1.0)
    m = MLS(basis="quadratic", edge_support=1.25)
    op = m.operator(lat)
    base = m.support_factor() * 2 * lat.section_radius
    X = lat.positions
    inner = np.all((X > X.min(axis=0) + 2.5 * base) & (X < X.max(axis=0) - 2.5 * base), axis=1)
    assert np.allclose(op.radius[inner], base)
    corners = [int(np.argmin(X[:, 0] + X[:, 1])), int(np.argmax(X[:, 0] + X[:, 1]))]
    assert np.allclose(op.radius[corners], 1.25 * base)


def test_strain_measures_match_reference():
    """Numba strain measures equal the numpy/eigh reference (1e-10: eigh rounding)."""
    rng = np.random.default_rng(0)
    F = np.zeros((500, 3, 3))
    F[:, :2, :2] = np.eye(2) + 0.3 * rng.standard_normal((500, 2, 2))
    F[:, 2, 2] = 1 + 0.2 * rng.random(500)
    F[:20, :2, :2] = np.eye(2) + 1e-9 * rng.standard_normal((20, 2, 2))
    for m in ("small", "green-lagrange", "hencky"):
        assert np.allclose(strain_from_F(F, m), strain_from_F_reference(F, m), rtol=0, atol=1e-10)


@settings(max_examples=50)
@given(st.floats(-math.pi, math.pi), st.floats(0.5, 2.0), st.floats(0.5, 2.0))
def test_hencky_of_stretch_and_rotation(angle, a, b):
    """F = Q diag(a, b, c): Hencky = Q diag(ln a, ln b) Q^T, rotation-free part exact (1e-13)."""
    Q = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    F = np.zeros((1, 3, 3))
    F[0, :2, :2] = Q @ np.diag([a, b])
    F[0, 2, 2] = 1.3
    h = strain_from_F(F, "hencky")[0]
    # b = F F^T = Q diag(a^2, b^2) Q^T, so h = Q diag(ln a, ln b) Q^T
    H = Q @ np.diag([math.log(a), math.log(b)]) @ Q.T
    assert np.allclose(h, [H[0, 0], H[1, 1], H[0, 1], math.log(1.3)], rtol=0, atol=1e-13)


def _off_surface(lat, d):
    X, L = lat.positions, 2 * lat.section_radius
    margin = 2 * d * L + 1.01 * L
    return ((X[:, 1] - X[:, 1].min() > margin) & (X[:, 1].max() - X[:, 1] > margin)
            & (X[:, 0].max() - X[:, 0] > margin))


def test_integration_consistency_least_squares_ring():
    """Ring-weighted LSQ: sum_k V_k dgrad_k/du_i = -(V_i/r_i) e_r off the free surface (regular
    lattice), axis column included (1e-12); the plain uniform LSQ gives 5/4 of it at the axis
    column."""
    lat = build_lattice("axisymmetric", 10, 2.5, width=1e-3)
    off = _off_surface(lat, 1.0)
    axis = np.zeros(lat.n_elements, dtype=bool)
    axis[lat.faces["axis"]] = True
    res = integration_residual(gradient_operator(LeastSquares(weighting="ring"), lat), lat)
    assert res["full"][off].max() < 1e-12
    uniform = LeastSquares(weighting="uniform", integration="nodal")
    res = integration_residual(gradient_operator(uniform, lat), lat)
    assert np.allclose(res["trace"][off & axis], 0.25, atol=1e-12)
    # the default integration = "auto" corrects the uniform operator there
    res = integration_residual(gradient_operator(LeastSquares(weighting="uniform"), lat), lat)
    assert res["full"][off].max() < 1e-9


def test_integration_consistency_mls_interior_regular():
    """Unweighted MLS on a regular lattice is consistent in the interior (translation invariance,
    1e-12) but not at the axis column (measured ~0.5 with mirror ghosts: reported, not a goal)."""
    lat = build_lattice("axisymmetric", 14, 2.5, width=1e-3)
    X, L = lat.positions, 2 * lat.section_radius
    for m in (MLS(), MLS(basis="quadratic", derivatives="diffuse")):
        off = _off_surface(lat, m.support_factor())
        interior = off & (X[:, 0] > 2 * m.support_factor() * L + 1.01 * L)
        res = integration_residual(gradient_operator(m, lat), lat)
        assert res["full"][interior].max() < 1e-12
        assert res["trace"][off & (X[:, 0] < L)].max() > 0.1


@pytest.mark.parametrize("model,order_int,order_all", [
    (LeastSquares(), 1.9, 0.9), (MLS(), 1.9, 0.9), (MLS(weight="gaussian"), 1.9, 0.9),
    (MLS(basis="quadratic"), 1.7, 1.7), (MLS(basis="quadratic", weight="quartic-spline"), 1.7, 1.7),
], ids=repr)
def test_convergence_order(model, order_int, order_all):
    """Regular lattice, smooth field, 16..64 columns across: interior order ~2 (symmetric stencils
    cancel the first error term), ~1 incl. boundaries for linear fits, ~2 for quadratic."""
    r = convergence_study(model, (16, 32, 64), repeat=1)
    assert r["order_interior"] > order_int
    assert r["order_all"] > order_all
    assert r["err_interior"][-1] < 0.01
