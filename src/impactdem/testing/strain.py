"""Conformance kit for strain recoveries: hypothesis strategies and ``check_*`` functions.

Any strain recovery (built-in or third-party) whose ``setup`` returns the CSR operator contract of
``impactdem.models.strain.operator`` can run :func:`run_strain_recovery_conformance`. A model may
declare ``consistency_order`` (1: affine fields, 2: quadratic fields reproduced exactly).

What "arbitrary affine" means in axisymmetry. A recovery with mirror ghosts (entries with sign -1)
fits u_r odd and u_z even in r. A polynomial field extends across the axis that way only if
u_r(-r, z) = -u_r(r, z) and u_z(-r, z) = u_z(r, z), so near the axis it reproduces exactly

- affine:    u_r = a r,            u_z = c0 + b z                  (3 of the 6 affine modes),
- quadratic: u_r = a r + e r z,    u_z = c0 + b z + f r^2 + g z^2,

which are exactly the axisymmetry-regular fields (u_r = 0 and du_z/dr = 0 on the axis). Elements
without ghost entries (and every element of a recovery without ghosts) reproduce *all* affine
(quadratic) fields. The checks verify the admissible fields at every element and the general
fields at the ghost-free elements. Elements with flag 2 (no fit) must have zero weights; elements
with flag 1 (degraded to linear) are exempt from the quadratic check only.

Tolerances: reproduction 1e-10 relative to the largest field coefficient or strain (floored at
1e-3, since the rounding error of u_j - u_i is absolute, ~1e-14 in strain),
rigid rotation 1e-12 absolute on Green-Lagrange and Hencky strain, order invariance 1e-12.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ..interfaces import LatticeData, Setup, SetupContext
from ..models.lattices.hexagonal import Hexagonal
from ..models.shapes import Cylinder, Rectangle
from ..models.strain.measures import strain_from_F
from ..models.strain.operator import FLAG_DEGRADED, FLAG_NONE, recover

REPRODUCTION_TOL = 1e-10
ROTATION_TOL = 1e-12
ORDER_TOL = 1e-12


# ----------------------------------------------------------------------------- lattices
def build_lattice(space: str, across: int, aspect: float = 1.5, *, width: float = 1e-3,
                  perturbation: float = 0.0, seed: int = 0, origin=(0.0, 0.0)) -> LatticeData:
    """A hexagonal lattice: ``across`` columns, length ``aspect`` x width [m]."""
    if space == "axisymmetric":
        shape = Cylinder(radius=width, length=aspect * width, base=origin[1])
    else:
        shape = Rectangle(width=width, height=aspect * width, x0=origin[0], y0=origin[1])
    return Hexagonal(elements_across=across, perturbation=perturbation, seed=seed).build(shape)


@st.composite
def lattices(draw, spaces=("plane-strain", "axisymmetric"), *, perturbed: bool | None = None,
             min_across: int = 2, max_across: int = 7):
    """Small hexagonal lattices (regular or perturbed by up to 25 % of R), any scale/origin."""
    space = draw(st.sampled_from(spaces))
    across = draw(st.integers(min_across, max_across))
    aspect = draw(st.floats(0.8, 2.5))
    width = draw(st.sampled_from([1e-3, 3.2e-3, 0.05]))
    if perturbed is None:
        pert = draw(st.one_of(st.just(0.0), st.floats(0.01, 0.25)))
    else:
        pert = draw(st.floats(0.01, 0.25)) if perturbed else 0.0
    seed = draw(st.integers(0, 2 ** 16))
    ox = 0.0 if space == "axisymmetric" else draw(st.floats(-2.0, 2.0)) * width
    oy = draw(st.floats(-2.0, 2.0)) * width
    return build_lattice(space, across, aspect, width=width, perturbation=pert, seed=seed,
                         origin=(ox, oy))


def coefficients(n: int, lo: float = -0.5, hi: float = 0.5):
    return st.lists(st.floats(lo, hi, allow_nan=False), min_size=n, max_size=n).map(np.array)


# ----------------------------------------------------------------------------- helpers
def _context(lattice: LatticeData) -> SetupContext:
    X = lattice.positions.copy()
    return SetupContext(scene=None, lattice=lattice, material=None,
                        arrays={"x": X.copy(), "X": X, "links": lattice.links.copy(),
                                "volume": lattice.volume}, models={})


def setup_of(model, lattice) -> Setup:
    return model.setup(_context(lattice))


def _ghost_rows(setup: Setup) -> np.ndarray:
    """(n,) bool: elements whose operator row contains a mirror-ghost entry (sign -1)."""
    ptr, sign = setup.shared["strain.ptr"], setup.shared["strain.sign"]
    n = ptr.size - 1
    owner = np.repeat(np.arange(n), np.diff(ptr))
    out = np.zeros(n, dtype=bool)
    out[owner[sign < 0]] = True
    return out


def _grad_err(F, H_exact, rows, scale) -> float:
    if not rows.any():
        return 0.0
    return float(np.abs(F[rows, :2, :2] - np.eye(2) - H_exact[rows]).max() / scale)


def _frame(lattice):
    """Origin and length scale for manufactured fields (keeps coefficients O(1))."""
    X = lattice.positions
    ell = float(np.ptp(X, axis=0).max()) or 1.0
    c = X.mean(axis=0)
    if lattice.axisymmetric:
        c = np.array([0.0, c[1]])
    return c, ell


def affine_field(lattice, coef, *, admissible: bool):
    """(u, H): u = ell (H xi + c), xi = (X - X_c)/ell; admissible: u_r = a r, u_z = c0 + b z."""
    c0, ell = _frame(lattice)
    xi = (lattice.positions - c0) / ell
    if admissible:
        H = np.array([[coef[0], 0.0], [0.0, coef[1]]])
        c = np.array([0.0, coef[2]])
    else:
        H = coef[:4].reshape(2, 2)
        c = coef[4:6]
    u = ell * (xi @ H.T + c)
    return u, np.broadcast_to(H, (lattice.n_elements, 2, 2))


def quadratic_field(lattice, coef, *, admissible: bool):
    """(u, grad u) of a quadratic field (admissible: u_r in {r, rz}, u_z in {1, z, r^2, z^2})."""
    c0, ell = _frame(lattice)
    x, y = ((lattice.positions - c0) / ell).T
    a = coef
    if admissible:
        ur = a[0] * x + a[1] * x * y
        uz = a[2] + a[3] * y + a[4] * x * x + a[5] * y * y
        dur = np.stack([a[0] + a[1] * y, a[1] * x], axis=1)
        duz = np.stack([2 * a[4] * x, a[3] + 2 * a[5] * y], axis=1)
    else:
        ur = a[0] + a[1] * x + a[2] * y + a[3] * x * x + a[4] * x * y + a[5] * y * y
        uz = a[6] + a[7] * x + a[8] * y + a[9] * x * x + a[10] * x * y + a[11] * y * y
        dur = np.stack([a[1] + 2 * a[3] * x + a[4] * y, a[2] + a[4] * x + 2 * a[5] * y], axis=1)
        duz = np.stack([a[7] + 2 * a[9] * x + a[10] * y, a[8] + a[10] * x + 2 * a[11] * y],
                       axis=1)
    return ell * np.column_stack([ur, uz]), np.stack([dur, duz], axis=1)


# ----------------------------------------------------------------------------- checks
def check_operator_contract(model, lattice) -> Setup:
    """Shapes, dtypes and value ranges of the shared arrays; one ``strain`` kernel."""
    s = setup_of(model, lattice)
    n = lattice.n_elements
    sh = s.shared
    for key in ("strain.ptr", "strain.idx", "strain.grad", "strain.sign", "strain.flag", "F"):
        assert key in sh, f"setup must share {key!r}"
    ptr, idx, grad, sign, flag = (sh[k] for k in ("strain.ptr", "strain.idx", "strain.grad",
                                                  "strain.sign", "strain.flag"))
    assert ptr.dtype == np.int64 and ptr.shape == (n + 1,) and ptr[0] == 0
    assert np.all(np.diff(ptr) >= 0) and ptr[-1] == idx.size
    assert idx.dtype == np.int64 and np.all((idx >= 0) & (idx < n))
    assert grad.dtype == np.float64 and grad.shape == (idx.size, 2) and np.isfinite(grad).all()
    assert sign.shape == (idx.size,) and np.all(np.abs(sign) == 1.0)
    if not lattice.axisymmetric:
        assert np.all(sign == 1.0), "mirror ghosts only exist in axisymmetry"
    assert flag.dtype == np.int8 and flag.shape == (n,) and np.all((flag >= 0) & (flag <= 2))
    assert sh["F"].shape == (n, 3, 3)
    none = np.repeat(flag == FLAG_NONE, np.diff(ptr))
    assert np.all(grad[none] == 0.0), "flag 2 (no fit) must have zero weights"
    assert [k.phase for k in s.kernels].count("strain") == 1
    return s


def check_affine_reproduction(model, lattice, coef, tol: float = REPRODUCTION_TOL) -> dict:
    """Affine fields are recovered exactly; returns the verified element masks.

    ``coef`` (6,): H (row-major) and c of u = ell (H xi + c). Admissible fields (coef[0], coef[3],
    coef[5] used as a, b, c0) are checked at every fitted element, the general field where the
    operator row has no ghost entries.
    """
    s = setup_of(model, lattice)
    flag = s.shared["strain.flag"]
    fitted = flag < FLAG_NONE
    ghost = _ghost_rows(s)
    scale = max(float(np.abs(coef).max()), 1e-3)
    u, H = affine_field(lattice, coef, admissible=False)
    err = _grad_err(recover(model, lattice, u, setup=s), H, fitted & ~ghost, scale)
    assert err < tol, f"affine field not reproduced: rel. error {err:.3e}"
    if lattice.axisymmetric:
        u, H = affine_field(lattice, coef[[0, 3, 5]], admissible=True)
        err = _grad_err(recover(model, lattice, u, setup=s), H, fitted, scale)
        assert err < tol, f"axisymmetry-admissible affine field not reproduced: {err:.3e}"
    return {"general": fitted & ~ghost, "admissible": fitted}


def check_quadratic_reproduction(model, lattice, coef, tol: float = REPRODUCTION_TOL) -> None:
    """Quadratic fields are recovered exactly where the full (flag 0) quadratic fit was used."""
    s = setup_of(model, lattice)
    full = s.shared["strain.flag"] == 0
    ghost = _ghost_rows(s)
    scale = max(float(np.abs(coef).max()), 1e-3)
    u, G = quadratic_field(lattice, coef, admissible=False)
    err = _grad_err(recover(model, lattice, u, setup=s), G, full & ~ghost, scale)
    assert err < tol, f"quadratic field not reproduced: rel. error {err:.3e}"
    if lattice.axisymmetric:
        u, G = quadratic_field(lattice, coef[:6], admissible=True)
        err = _grad_err(recover(model, lattice, u, setup=s), G, full, scale)
        assert err < tol, f"admissible quadratic field not reproduced: rel. error {err:.3e}"


def check_rigid_rotation(model, lattice, angle: float, shift=(0.0, 0.0),
                         tol: float = ROTATION_TOL) -> None:
    """Plane strain: x = Q X + t gives zero Green-Lagrange and Hencky strain (F from positions)."""
    assert not lattice.axisymmetric, "a rigid rotation is not axisymmetric"
    s = setup_of(model, lattice)
    fitted = s.shared["strain.flag"] < FLAG_NONE
    c, ell = _frame(lattice)
    Q = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    X = lattice.positions
    x = c + (X - c) @ Q.T + ell * np.asarray(shift)
    F = recover(model, lattice, x - X, setup=s)
    for measure in ("green-lagrange", "hencky"):
        E = strain_from_F(F[fitted], measure)
        err = float(np.abs(E).max()) if E.size else 0.0
        assert err < tol, f"rigid rotation {angle:.3f} rad gives {measure} strain {err:.3e}"


def check_order_invariance(model, lattice, seed: int, tol: float = ORDER_TOL) -> None:
    """F does not depend on the order of the link list nor of the CSR entries within a row."""
    rng = np.random.default_rng(seed)
    u = 0.01 * _frame(lattice)[1] * rng.standard_normal((lattice.n_elements, 2))
    s = setup_of(model, lattice)
    F0 = recover(model, lattice, u, setup=s)
    scale = max(float(np.abs(F0[:, :2, :2] - np.eye(2)).max()), 1e-12)
    perm = rng.permutation(lattice.n_links)
    shuffled = LatticeData(**{**_fields(lattice), "links": lattice.links[perm].copy()})
    F1 = recover(model, shuffled, u)
    err = float(np.abs(F1 - F0).max()) / scale
    assert err < tol, f"F depends on the link order: rel. difference {err:.3e}"
    ptr = s.shared["strain.ptr"]
    order = np.concatenate([ptr[i] + rng.permutation(ptr[i + 1] - ptr[i])
                            for i in range(ptr.size - 1)] or [np.empty(0, np.int64)])
    sh = dict(s.shared)
    for k in ("strain.idx", "strain.grad", "strain.sign"):
        sh[k] = np.ascontiguousarray(sh[k][order])
    F2 = recover(model, lattice, u, setup=Setup(arrays=s.arrays, kernels=s.kernels, shared=sh))
    err = float(np.abs(F2 - F0).max()) / scale
    assert err < tol, f"F depends on the CSR entry order: rel. difference {err:.3e}"


def _fields(lattice) -> dict:
    import attrs

    return {f.name: getattr(lattice, f.name) for f in attrs.fields(type(lattice))}


def check_radial_expansion(model, lattice, eps: float, tol: float = REPRODUCTION_TOL) -> None:
    """Axisymmetry: u_r = eps r, u_z = 0 gives eps_rr = eps_tt = eps exactly (axis column too)."""
    assert lattice.axisymmetric
    s = setup_of(model, lattice)
    fitted = s.shared["strain.flag"] < FLAG_NONE
    u = np.column_stack([eps * lattice.positions[:, 0], np.zeros(lattice.n_elements)])
    F = recover(model, lattice, u, setup=s)[fitted]
    e = np.abs(np.stack([F[:, 0, 0] - 1 - eps, F[:, 2, 2] - 1 - eps, F[:, 1, 1] - 1,
                         F[:, 0, 1], F[:, 1, 0]])).max() if F.size else 0.0
    scale = max(abs(eps), 1e-3)  # rounding floor ~1e-14 absolute, as for the affine checks
    assert e < tol * scale, f"uniform radial expansion: eps_rr/eps_tt error {e / scale:.3e}"
    axis = lattice.faces.get("axis")
    if axis is not None and lattice.n_elements > 3 * axis.size:
        assert fitted[axis].all(), "the column next to the axis must be fitted"


def check_fallback(model, *, space: str = "plane-strain", margin: float = 4.0) -> None:
    """Regions with too few (or collinear / co-conic) visible neighbours are flagged.

    1. an element whose links are all broken is flagged 2 with zero weights;
    2. a region whose only intact links are along one direction (collinear chains) is flagged 2
       (checked deeper than ``margin`` lattice spacings inside the region);
    3. a recovery of ``consistency_order`` 2 on a two-column strip (all nodes on two lines, one
       conic) falls back to linear (flag 1) and still reproduces affine fields.
    """
    lat = build_lattice(space, 6, 3.0)
    X, links = lat.positions, lat.links
    iso = int(np.argmin(np.sum((X - X.mean(axis=0)) ** 2, axis=1)))
    keep = ~np.any(links == iso, axis=1)
    cut = LatticeData(**{**_fields(lat), "links": links[keep]})
    s = setup_of(model, cut)
    ptr, flag, grad = (s.shared[k] for k in ("strain.ptr", "strain.flag", "strain.grad"))
    assert flag[iso] == FLAG_NONE, f"isolated element not flagged (flag {flag[iso]})"
    assert np.all(grad[ptr[iso]:ptr[iso + 1]] == 0.0)
    # region: the upper part keeps only the links along axis 1 (collinear chains); elements of it
    # further than ``margin`` from the rest see only their chain (and, next to the axis, its
    # mirror image, which is a valid stencil: those rows are skipped)
    L = 2.0 * lat.section_radius
    d = X[links[:, 1]] - X[links[:, 0]]
    y_cut = X[:, 1].min() + 0.3 * np.ptp(X[:, 1])
    upper = X[:, 1] > y_cut
    along = np.abs(d[:, 0]) < 1e-9 * np.abs(d[:, 1]).max()
    keep = along | ~(upper[links[:, 0]] | upper[links[:, 1]])
    chains = LatticeData(**{**_fields(lat), "links": links[keep]})
    s = setup_of(model, chains)
    flag = s.shared["strain.flag"]
    deep = (X[:, 1] > y_cut + margin * L) & ~_ghost_rows(s)
    assert deep.any() and np.all(flag[deep] == FLAG_NONE), \
        "elements with only collinear visible neighbours must be flagged 2"
    if getattr(model, "consistency_order", 1) >= 2:
        strip = build_lattice("plane-strain", 2, 3.0)
        flag = setup_of(model, strip).shared["strain.flag"]
        assert np.all(flag == FLAG_DEGRADED), "a two-column strip must fall back to linear"
        check_affine_reproduction(model, strip, np.array([0.1, -0.2, 0.3, 0.05, 0.01, 0.02]))


def integration_residual(setup_or_shared, lattice) -> dict[str, np.ndarray]:
    """Integration-consistency residuals of the operator, relative to V_i / r_i (axisymmetry).

    B^a_i = sum_k V_k d(grad u_a)_k / du_a,i (a = r, z; the ghost sign enters u_r only) should be
    -(V_i/r_i) e_r for both a at every element off the free surface; that makes uniform radial
    expansion (and any admissible constant stress) force-free with energy-consistent forces.
    Returns ``trace`` = |B^r_r + V/r| / (V/r) (what the hoop coupling sees) and ``full``
    = |B + (V/r) [e_r; e_r]|_F / (V/r) (all four components).
    """
    sh = getattr(setup_or_shared, "shared", setup_or_shared)
    ptr, idx, g, s = (sh[k] for k in ("strain.ptr", "strain.idx", "strain.grad", "strain.sign"))
    n = lattice.n_elements
    V, r = lattice.volume, lattice.positions[:, 0]
    owner = np.repeat(np.arange(n), np.diff(ptr))
    Br, Bz = np.zeros((n, 2)), np.zeros((n, 2))
    np.add.at(Br, idx, V[owner, None] * s[:, None] * g)
    np.add.at(Bz, idx, V[owner, None] * g)
    np.add.at(Br, owner, -V[owner, None] * g)
    np.add.at(Bz, owner, -V[owner, None] * g)
    c = V / r
    full = np.sqrt((Br[:, 0] + c) ** 2 + Br[:, 1] ** 2 + (Bz[:, 0] + c) ** 2 + Bz[:, 1] ** 2)
    return {"trace": np.abs(Br[:, 0] + c) / c, "full": full / c}


# ----------------------------------------------------------------------------- entry point
def _cfg(max_examples: int):
    return settings(max_examples=max_examples, deadline=None, database=None,
                    # one failure, as an AssertionError, not an ExceptionGroup of several
                    report_multiple_bugs=False,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def run_operator_contract(model, *, max_examples=10, spaces=("plane-strain", "axisymmetric")):
    @_cfg(max_examples)
    @given(lattices(spaces))
    def run(lat):
        check_operator_contract(model, lat)

    run()


def run_affine_reproduction(model, *, max_examples=10, spaces=("plane-strain", "axisymmetric")):
    @_cfg(max_examples)
    @given(lattices(spaces), coefficients(6))
    def run(lat, coef):
        check_affine_reproduction(model, lat, coef)

    run()


def run_quadratic_reproduction(model, *, max_examples=10,
                               spaces=("plane-strain", "axisymmetric")):
    @_cfg(max_examples)
    @given(lattices(spaces, min_across=3), coefficients(12))
    def run(lat, coef):
        check_quadratic_reproduction(model, lat, coef)

    run()


def run_rigid_rotation(model, *, max_examples=10):
    @_cfg(max_examples)
    @given(lattices(("plane-strain",)), st.floats(-math.pi, math.pi),
           st.tuples(st.floats(-1, 1), st.floats(-1, 1)))
    def run(lat, angle, shift):
        check_rigid_rotation(model, lat, angle, shift)

    run()


def run_order_invariance(model, *, max_examples=10, spaces=("plane-strain", "axisymmetric")):
    @_cfg(max_examples)
    @given(lattices(spaces), st.integers(0, 2 ** 16))
    def run(lat, seed):
        check_order_invariance(model, lat, seed)

    run()


def run_radial_expansion(model, *, max_examples=10):
    @_cfg(max_examples)
    @given(lattices(("axisymmetric",)), st.floats(-0.2, 0.2).filter(lambda e: abs(e) > 1e-6))
    def run(lat, eps):
        check_radial_expansion(model, lat, eps)

    run()


def run_fallback(model, *, spaces=("plane-strain", "axisymmetric")):
    for space in spaces:
        check_fallback(model, space=space)


def strain_recovery_checks(model, *, max_examples: int = 10,
                           spaces=("plane-strain", "axisymmetric")):
    """The applicable checks of ``model`` as :class:`impactdem.testing.Check` records (one test
    id each under :func:`impactdem.testing.parametrize_with_checks`)."""
    from .checks import Check

    n = {"max_examples": max_examples}
    sp = {"spaces": tuple(spaces)}
    yield Check("operator-contract", run_operator_contract, {**n, **sp})
    yield Check("affine-reproduction", run_affine_reproduction, {**n, **sp})
    if getattr(model, "consistency_order", 1) >= 2:
        yield Check("quadratic-reproduction", run_quadratic_reproduction, {**n, **sp})
    if "plane-strain" in spaces:
        yield Check("rigid-rotation", run_rigid_rotation, n)
    yield Check("order-invariance", run_order_invariance, {**n, **sp})
    if "axisymmetric" in spaces:
        yield Check("radial-expansion", run_radial_expansion, n)
    yield Check("fallback-flags", run_fallback, sp)


def run_strain_recovery_conformance(model, *, max_examples: int = 10,
                                    spaces=("plane-strain", "axisymmetric")) -> None:
    """Run every applicable check on ``model`` with hypothesis-generated lattices and fields."""
    for check in strain_recovery_checks(model, max_examples=max_examples, spaces=spaces):
        check(model)


# ----------------------------------------------------------------------------- convergence
def manufactured_field(X: np.ndarray, width: float, amplitude: float = 1e-3):
    """(u, grad u): u = a W (sin kx cos ky, cos kx sin(k y) / 2 + sin k(x+y) / 4), k = 2 pi / W."""
    k = 2.0 * math.pi / width
    x, y = X[:, 0], X[:, 1]
    a = amplitude * width
    u = a * np.column_stack([np.sin(k * x) * np.cos(k * y),
                             0.5 * np.cos(k * x) * np.sin(k * y) + 0.25 * np.sin(k * (x + y))])
    c = 0.25 * np.cos(k * (x + y))
    H = a * k * np.stack([
        np.column_stack([np.cos(k * x) * np.cos(k * y), -np.sin(k * x) * np.sin(k * y)]),
        np.column_stack([-0.5 * np.sin(k * x) * np.sin(k * y) + c,
                         0.5 * np.cos(k * x) * np.cos(k * y) + c])], axis=1)
    return u, H


def convergence_study(model, resolutions=(10, 20, 40, 80), *, perturbation: float = 0.0,
                      width: float = 1e-2, repeat: int = 5) -> dict:
    """Strain error of a smooth manufactured field on a plane-strain square vs lattice spacing.

    Error: max |eps_h - eps| over the elements (small strain, all components) relative to
    max |eps|, for the interior (centres at least W/4 from the boundary) and for all fitted
    elements. Returns spacings L [m], both errors, the observed orders (least-squares slope of
    log error vs log L) and the kernel cost [ns per element] at each resolution.
    """
    Ls, e_int, e_all, ns = [], [], [], []
    for across in resolutions:
        lat = build_lattice("plane-strain", across, 1.0, width=width, perturbation=perturbation,
                            seed=1)
        X = lat.positions
        s = setup_of(model, lat)
        u, H = manufactured_field(X, width)
        F = recover(model, lat, u, setup=s)
        sym = lambda G: 0.5 * (G + np.swapaxes(G, 1, 2))  # noqa: E731
        err = np.abs(sym(F[:, :2, :2] - np.eye(2)) - sym(H)).max(axis=(1, 2))
        ref = np.abs(sym(H)).max()
        inner = np.all((X > 0.25 * width) & (X < 0.75 * width), axis=1)
        fitted = s.shared["strain.flag"] < FLAG_NONE
        Ls.append(2.0 * lat.section_radius)
        e_int.append(err[inner].max() / ref)
        e_all.append(err[fitted].max() / ref)
        ns.append(kernel_ns_per_element(s, lat, repeat=repeat))
    lg = np.log(Ls)
    return {"L": np.array(Ls), "err_interior": np.array(e_int), "err_all": np.array(e_all),
            "order_interior": float(np.polyfit(lg, np.log(e_int), 1)[0]),
            "order_all": float(np.polyfit(lg, np.log(e_all), 1)[0]), "ns_per_element": ns}


def kernel_ns_per_element(setup: Setup, lattice, *, repeat: int = 5, min_time: float = 0.02):
    """Best-of-``repeat`` wall time of the model's ``strain`` kernel [ns per element]."""
    import time

    arrays = dict(_context(lattice).arrays)
    arrays.update(setup.shared)
    arrays.update({f"self.{k}": v for k, v in setup.arrays.items()})
    arrays["x"] = lattice.positions * (1.0 + 1e-3)
    kern = next(k for k in setup.kernels if k.phase == "strain")
    args = [arrays[a] for a in kern.args]
    kern.function(*args)
    best = math.inf
    for _ in range(repeat):
        calls, t0 = 0, time.perf_counter()
        while True:
            kern.function(*args)
            calls += 1
            dt = time.perf_counter() - t0
            if dt > min_time:
                break
        best = min(best, dt / calls)
    return 1e9 * best / lattice.n_elements
