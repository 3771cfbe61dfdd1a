"""Conformance checks of a material's optional 3D stress update (``stress_setup_3d``,
contracts/material.py), run on independent elements like the 2D kit (testing/material.py).

Each element follows its own full 3 x 3 deformation path (no block structure). Checks:

- ``contract-3d``: a ``stress`` kernel, the shared ``P`` (n, 3, 3) and ``sigma`` (n, 6) arrays,
  ``plastic_strain`` declared if the material yields; elements without a strain fit
  (``strain.flag`` = 2) carry no stress and keep their state;
- ``elastic-limit-3d``: at small strain (|F - I| <= 1e-5) sigma equals linear isotropic
  elasticity lambda tr(eps) I + 2 mu eps, eps = sym(F - I), to ``LINEAR_TOL`` x |F - I|
  relative (every finite-strain law departs from it at second order; 20 covers the O(1)
  coefficients of the neo-Hookean and Hencky laws with lambda/mu up to ~50, nu 0.49), and no
  plastic work;
- ``objectivity-3d``: a superposed 3D rotation Q(s) rotates sigma (Q sigma Q^T) and P (Q P) and
  leaves state, energy and plastic work unchanged, to ``OBJECTIVITY_TOL`` (the energy plus a
  round-off floor of 1e-14 (lambda + 2 mu) sum V);
- ``uniaxial-yield-3d`` (materials that yield): uniaxial stress along a rotated axis at dt = 0
  (lateral stretch solved to zero lateral stress): the first step that flows lies within
  ``YIELD_TOL_3D`` (2 %, the issue's tolerance) of the quasi-static initial yield stress
  ``yield_law().yield_stress`` (so dt = 0 must give the rate-independent limit), and after
  yield the axial Kirchhoff stress equals the flow stress the return map had to meet
  (``yield_stress_after``, or yield stress + H eps_p for linear laws) within 2 %;
- ``rate-independent-limit-3d`` (laws with ``linear_hardening_limit()``): the reduced law's 3D
  update follows the equivalent built-in's 3D update at every dt to ``LIMIT_TOL``.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import example, given
from hypothesis import strategies as st

from ..contracts.material import has_3d_update
from ..interfaces import LatticeData
from .material import (
    DTS,
    LIMIT_TOL,
    N_ELEMENTS,
    OBJECTIVITY_TOL,
    STEPS,
    StressDriver,
    _rel,
    _settings,
)

LINEAR_TOL = 20.0
YIELD_TOL_3D = 0.02
VOIGT = ((0, 0), (1, 1), (2, 2), (0, 1), (1, 2), (0, 2))


def _points3(n: int, seed: int = 0) -> LatticeData:
    rng = np.random.default_rng(seed)
    X = rng.random((n, 3)) * 1e-3
    vol = 1e-9 * (0.5 + rng.random(n))
    return LatticeData(space="3d", positions=X, section_radius=1e-4, volume=vol,
                       cell_area=vol / 1e-4, links=np.zeros((0, 2), np.int64), faces={},
                       surface_offset=np.zeros(n), axis_names=("x", "y", "z"))


class StressDriver3D(StressDriver):
    """The material's 3D ``stress`` kernels on ``n`` independent elements (the 2D driver with
    points in 3D, the strain-fit flags the 3D update reads, and ``stress_setup_3d``)."""

    @staticmethod
    def lattice(n: int) -> LatticeData:
        return _points3(n)

    @staticmethod
    def extra_arrays(n: int) -> dict:
        return {"strain.flag": np.zeros(n, np.int64)}

    @staticmethod
    def stress_setup(material, ctx):
        return material.stress_setup_3d(ctx)

    def sigma_tensor(self) -> np.ndarray:
        return tensor(self.arrays["sigma"])


def tensor(s6: np.ndarray) -> np.ndarray:
    """(n, 3, 3) symmetric tensors from (n, 6) xx, yy, zz, xy, yz, xz."""
    S = np.empty((s6.shape[0], 3, 3))
    for c, (a, b) in enumerate(VOIGT):
        S[:, a, b] = S[:, b, a] = s6[:, c]
    return S


def rotations3(rng, n: int, angle=None) -> np.ndarray:
    """(n, 3, 3) rotations about random axes by random angles (or by ``angle`` [rad])."""
    axis = rng.standard_normal((n, 3))
    axis /= np.linalg.norm(axis, axis=1)[:, None]
    th = rng.uniform(-math.pi, math.pi, n) if angle is None else np.full(n, angle)
    K = np.zeros((n, 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    K -= np.swapaxes(K, 1, 2)
    s, c = np.sin(th)[:, None, None], np.cos(th)[:, None, None]
    return np.eye(3) + s * K + (1 - c) * K @ K


def deformation_paths3(seed: int, amplitude: float, n: int = N_ELEMENTS, steps: int = STEPS):
    """(steps, n, 3, 3): I -> I + G1 -> I + G1/2 -> I + G2, piecewise linear, G full random
    3 x 3 with Frobenius norm ``amplitude``."""
    rng = np.random.default_rng(seed)

    def G():
        g = rng.standard_normal((n, 3, 3))
        return amplitude * g / np.linalg.norm(g, axis=(1, 2))[:, None, None]

    G1, G2 = G(), G()
    way = [np.zeros_like(G1), G1, 0.5 * G1, G2]
    s = np.linspace(0.0, 3.0, steps + 1)[1:]
    out = np.empty((steps, n, 3, 3))
    for k, sk in enumerate(s):
        j = min(int(sk), 2)
        w = sk - j
        out[k] = np.eye(3) + (1 - w) * way[j] + w * way[j + 1]
    return out


# ----------------------------------------------------------------------------- checks
def check_contract_3d(material) -> None:
    assert has_3d_update(material), f"{material.name!r} has no stress_setup_3d"
    d = StressDriver3D(material)
    n = d.arrays["F"].shape[0]
    assert d.kernels, "stress_setup_3d returned no kernel of phase 'stress'"
    for name, shape in (("P", (n, 3, 3)), ("sigma", (n, 6))):
        assert name in d.setup.shared, f"stress_setup_3d must share {name!r}"
        assert d.arrays[name].shape == shape, f"{name!r} must have shape {shape}"
    if material.yield_law().yields:
        assert d.output_array("plastic_strain") is not None, \
            "a yielding material must declare the output 'plastic_strain'"
    d.arrays["strain.flag"][0] = 2
    before = d.state()
    d.step(np.tile(np.diag([1.2, 0.9, 1.05]), (n, 1, 1)), 1e-7)
    assert np.all(d.arrays["P"][0] == 0.0) and np.all(d.arrays["sigma"][0] == 0.0), \
        "an element without a strain fit (strain.flag = 2) must carry no stress"
    assert np.abs(d.arrays["sigma"][1]).max() > 0.0
    for k, v in before.items():
        assert np.array_equal(d.arrays[k][0], v[0]), f"state {k} changed without a strain fit"


def check_elastic_limit_3d(material, max_examples: int = 10) -> None:
    lam, mu = material.lame_lambda, material.shear_modulus

    @_settings(max_examples)
    @given(st.integers(0, 2 ** 31), st.floats(1e-7, 1e-5), st.sampled_from(DTS))
    def run(seed, amplitude, dt):
        d = StressDriver3D(material)
        for F in deformation_paths3(seed, amplitude, steps=6):
            d.step(F, dt)
            G = F - np.eye(3)
            eps = 0.5 * (G + np.swapaxes(G, 1, 2))
            lin = lam * np.trace(eps, axis1=1, axis2=2)[:, None, None] * np.eye(3) + 2 * mu * eps
            g = float(np.linalg.norm(G, axis=(1, 2)).max())
            err = _rel(d.sigma_tensor(), lin)
            assert err <= LINEAR_TOL * g, \
                f"sigma departs from linear elasticity by {err:.3g} at |F - I| = {g:.3g}"
            assert d.plastic_work == 0.0, "plastic work at small strain"

    run()


def check_objectivity_3d(material, max_examples: int = 10) -> None:
    @_settings(max_examples)
    @given(st.integers(0, 2 ** 31), st.floats(1e-3, 0.3), st.sampled_from(DTS))
    @example(seed=1, amplitude=0.1, dt=0.0)
    def run(seed, amplitude, dt):
        a, b = StressDriver3D(material), StressDriver3D(material)
        paths = deformation_paths3(seed, amplitude)
        rng = np.random.default_rng(seed + 1)
        axis = rotations3(rng, paths.shape[1])  # a fixed random rotation per element ...
        for k, F in enumerate(paths):
            # ... superposed progressively (the last step a quarter turn more)
            Q = axis @ rotations3(np.random.default_rng(seed), paths.shape[1],
                                  0.5 * math.pi * (k + 1) / len(paths))
            ea, eb = a.step(F, dt), b.step(Q @ F, dt)
            Sa = a.sigma_tensor()
            R = Q @ Sa @ np.swapaxes(Q, 1, 2)
            scale = max(float(np.abs(Sa).max()), 1e-300)
            assert _rel(b.sigma_tensor(), R, scale) < OBJECTIVITY_TOL, \
                "sigma does not rotate with Q"
            assert _rel(b.arrays["P"], Q @ a.arrays["P"]) < OBJECTIVITY_TOL, "P != Q P"
            for name, arr in a.state().items():
                other = b.arrays[name]
                assert np.abs(other - arr).max() <= OBJECTIVITY_TOL * max(
                    float(np.abs(arr).max()), 1.0), f"state {name} depends on the rotation"
            assert abs(ea - eb) <= OBJECTIVITY_TOL * abs(ea) + floor, "stored energy"
            assert abs(a.plastic_work - b.plastic_work) <= OBJECTIVITY_TOL * max(
                a.plastic_work, 1e-300), "plastic work"

    # energies written from O(1) invariants (neo-Hookean: tr C - 3, ln J) lose ~1e-16 of the
    # modulus per element to cancellation: an absolute floor of 1e-14 (lambda + 2 mu) sum V
    floor = 1e-14 * (material.lame_lambda + 2.0 * material.shear_modulus) * float(
        StressDriver3D(material).arrays["volume"].sum())
    run()


def uniaxial_stress_path(material, strain_end: float, steps: int, dt: float = 0.0,
                         seed: int = 0, n: int = 2) -> dict:
    """Uniaxial stress along a random axis n_a (one per element): F = R diag(lambda, lt, lt)
    R^T, lambda = exp(eps_k), the lateral stretch lt solved (secant) to zero lateral stress
    (1e-10 of the axial). Returns the axial log strain, the axial Kirchhoff and Cauchy
    stresses (steps, n) [Pa], the plastic strain (steps, n), the flow stress the update had
    to meet (steps, n) [Pa] and the temperature (steps, n) [K] (NaN where unknown)."""
    d = StressDriver3D(material, n)
    R = rotations3(np.random.default_rng(seed), n)
    eps = np.linspace(0.0, strain_end, steps + 1)[1:]
    nu = material.poisson_ratio
    out = {k: np.empty((steps, n)) for k in ("tau", "sigma", "eps_p", "flow", "temperature")}
    loc = d.output_array("plastic_strain")
    loc_t = d.output_array("temperature")

    def F_of(lam, lt):
        D = np.zeros((n, 3, 3))
        D[:, 0, 0], D[:, 1, 1], D[:, 2, 2] = lam, lt, lt
        return R @ D @ np.swapaxes(R, 1, 2)

    def lateral(lam, lt, saved, energy):
        d.restore(saved, energy)
        d.step(F_of(lam, lt), dt)
        S = np.swapaxes(R, 1, 2) @ d.sigma_tensor() @ R  # in the loading frame
        return 0.5 * (S[:, 1, 1] + S[:, 2, 2]), S[:, 0, 0]

    lt = np.ones(n)
    for k, e in enumerate(eps):
        lam = math.exp(e)
        saved, energy = d.state(), d.arrays["energy"].copy()
        x0 = lt * math.exp(-nu * (eps[1] - eps[0]))
        f0, _ = lateral(lam, x0, saved, energy)
        x1 = x0 * (1.0 - 1e-7)
        for _ in range(60):
            f1, ax = lateral(lam, x1, saved, energy)
            if np.abs(f1).max() <= 1e-10 * max(float(np.abs(ax).max()), 1.0):
                break
            slope = np.where(x1 != x0, (f1 - f0) / (x1 - x0 + 1e-300), 1.0)
            x0, f0 = x1, f1
            x1 = x1 - f1 / np.where(slope != 0.0, slope, 1.0)
        before = saved
        lt = x1
        J = lam * lt * lt
        out["sigma"][k] = ax
        out["tau"][k] = ax * J
        out["eps_p"][k] = d.output("plastic_strain") if loc is not None else 0.0
        out["temperature"][k] = d.output("temperature") if loc_t is not None else np.nan
        fn = getattr(material, "yield_stress_after", None)
        if loc is None:
            out["flow"][k] = np.nan
        elif fn is not None:
            out["flow"][k] = fn(before[loc[0]], d.arrays[loc[0]], dt)
        else:
            lin = material.yield_law().linear_parameters()
            out["flow"][k] = np.nan if lin is None else lin[0] + lin[1] * out["eps_p"][k]
    out["strain"] = eps
    return out


def check_uniaxial_yield_3d(material) -> None:
    law = material.yield_law()
    y0 = law.yield_stress
    E = material.youngs_modulus
    r = uniaxial_stress_path(material, 5.0 * y0 / E, 100, dt=0.0)
    flowed = r["eps_p"] > 0.0
    assert flowed.any(), "uniaxial stress to 5 yield strains never yielded"
    for col in range(flowed.shape[1]):
        k = int(np.argmax(flowed[:, col]))
        assert k > 0, "yielded at the first step of 0.05 yield strains"
        hi = E * r["strain"][k]  # elastic prediction at the first plastic step
        lo = r["tau"][k - 1, col]  # the last elastic stress
        assert lo <= y0 * (1 + YIELD_TOL_3D) and hi >= y0 * (1 - YIELD_TOL_3D), \
            f"yield onset between {lo:.4g} and {hi:.4g} Pa, not at {y0:.4g} Pa (2 %)"
    flow = r["flow"][flowed]
    assert np.all(np.isfinite(flow)), ("a material that is not linear hardening must provide "
                                       "yield_stress_after(before, after, dt)")
    err = np.abs(r["tau"][flowed] - flow) / flow
    assert err.max() < YIELD_TOL_3D, f"axial stress off the flow stress by {err.max():.3g}"


def check_rate_independent_limit_3d(material, max_examples: int = 10) -> None:
    reduced, equivalent = material.linear_hardening_limit()
    ey = equivalent.yield_law().yield_stress / equivalent.youngs_modulus

    @_settings(max_examples)
    @given(st.integers(0, 2 ** 31), st.floats(min(0.1, 3.0 * ey), min(0.3, 100.0 * ey)),
           st.sampled_from(DTS))
    def run(seed, amplitude, dt):
        a, b = StressDriver3D(reduced), StressDriver3D(equivalent)
        la, lb = a.output_array("plastic_strain"), b.output_array("plastic_strain")
        for F in deformation_paths3(seed, amplitude):
            ea, eb = a.step(F, dt), b.step(F, dt)
            assert _rel(a.arrays["sigma"], b.arrays["sigma"]) < LIMIT_TOL, \
                f"3D stress differs from {equivalent.name!r} (dt = {dt:g} s)"
            pa, pb = a.arrays[la[0]][:, la[1]], b.arrays[lb[0]][:, lb[1]]
            assert _rel(pa, pb, max(float(np.abs(pb).max()), 1e-12)) < LIMIT_TOL, \
                "plastic strain differs"
            assert abs(ea - eb) <= LIMIT_TOL * abs(eb), "stored energy differs"
        assert b.plastic_work > 0.0, "the path never yielded (the check would be vacuous)"

    run()


def material_checks_3d(material, *, max_examples: int = 10):
    """The 3D checks that apply to ``material`` (none without ``stress_setup_3d``)."""
    from .checks import Check

    if not has_3d_update(material):
        return
    yield Check("contract-3d", check_contract_3d)
    yield Check("elastic-limit-3d", check_elastic_limit_3d, {"max_examples": max_examples})
    yield Check("objectivity-3d", check_objectivity_3d, {"max_examples": max_examples})
    if material.yield_law().yields:
        yield Check("uniaxial-yield-3d", check_uniaxial_yield_3d)
    if material.linear_hardening_limit() is not None:
        yield Check("rate-independent-limit-3d", check_rate_independent_limit_3d,
                    {"max_examples": max_examples})
