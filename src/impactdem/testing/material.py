"""Conformance checks for materials (kind ``material``), run on a set of independent elements.

The material's stress kernel is driven directly (no lattice dynamics): each of ``N_ELEMENTS``
elements follows its own random deformation path F(s) (load, partial unload, reload in another
direction; in-plane 2x2 block plus the hoop/out-of-plane stretch), in ``STEPS`` updates with a
time step dt drawn from {0, 1 ns, 0.1 us, 10 us} (0 is what the engine's time-step calibration
passes). Checks (:func:`material_checks`):

- ``contract``: :func:`impactdem.contracts.material.problems` is empty, the set-up has a
  ``stress`` kernel and declares the ``plastic_strain`` output if the material yields;
- ``elastic-exact``: on paths kept below half the initial yield stress, P, sigma and the stored
  energy equal the closed-form Hencky law (K tr e I + 2 mu dev e, e = ½ ln F F^T) to
  ``ELASTIC_TOL`` relative, and no plastic work appears;
- ``objectivity``: a superposed rotation Q(s) (any angle) rotates sigma (Q sigma Q^T) and P (Q P)
  and leaves every state array and energy unchanged, to ``OBJECTIVITY_TOL``;
- ``yield-surface``: after every update, elements that flowed have von Mises Kirchhoff stress
  equal to the flow stress the return map had to meet (``yield_stress_after``; for linear laws
  yield stress + H eps_p) to ``YIELD_TOL`` relative; the others lie inside it;
- ``dissipation``: plastic work increments >= 0 and eps_p never decreases;
- ``rate-independent-limit`` (laws with ``linear_hardening_limit()``): the reduced law (C = 0,
  no heating, linear hardening) follows the equivalent built-in linear-hardening path at every
  dt, to ``LIMIT_TOL``;
- the 3D checks of :mod:`impactdem.testing.material3d` when the material has the optional
  ``stress_setup_3d`` (uniaxial-stress yield within 2 %, small-strain linear limit, 3D
  objectivity, the dt = 0 and linear-hardening limits);
- ``adiabatic-heating`` (laws with a ``temperature`` output): sum rho c_p V dT = beta dW_p per
  update to ``HEAT_TOL`` relative (plus 8 ulp of T, the round-off of a temperature
  difference), and only elements that flowed heat up.

Tolerances: all quantities are double-precision closed forms of the same logarithmic strain, so
round-off is ~1e-14 of the stress; the return map converges to 1e-13 of q. ``ELASTIC_TOL`` and
``OBJECTIVITY_TOL`` (1e-9) allow for log/exp/eigenvector round-off at stretches up to 1.3;
``YIELD_TOL`` 1e-8 for the return-map tolerance; ``LIMIT_TOL`` 1e-9; ``HEAT_TOL`` 1e-10.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from ..contracts.material import problems
from ..interfaces import LatticeData, SetupContext, resolve
from .checks import Check

N_ELEMENTS = 8
STEPS = 30
DTS = (0.0, 1e-9, 1e-7, 1e-5)
ELASTIC_TOL = 1e-9
OBJECTIVITY_TOL = 1e-9
YIELD_TOL = 1e-8
LIMIT_TOL = 1e-9
HEAT_TOL = 1e-10
PREFIX = "material"


# ----------------------------------------------------------------------------- driver
def _points(n: int, seed: int = 0) -> LatticeData:
    rng = np.random.default_rng(seed)
    X = np.column_stack([1e-3 + rng.random(n) * 1e-3, rng.random(n) * 1e-3])
    vol = 1e-9 * (0.5 + rng.random(n))
    return LatticeData(space="axisymmetric", positions=X, section_radius=1e-4, volume=vol,
                       cell_area=vol / (2 * math.pi * X[:, 0]), links=np.zeros((0, 2), np.int64),
                       faces={}, surface_offset=np.zeros(n))


class StressDriver:
    """The material's ``stress`` kernels on ``n`` independent elements."""

    def __init__(self, material, n: int = N_ELEMENTS):
        lat = self.lattice(n)
        self.material = material
        self.arrays = {"x": lat.positions.copy(), "X": lat.positions.copy(),
                       "volume": lat.volume.copy(), "energy": np.zeros(8),
                       "F": np.tile(np.eye(3), (n, 1, 1)), **self.extra_arrays(n)}
        ctx = SetupContext(scene=None, lattice=lat, material=material, arrays=self.arrays,
                           models={}, key="material")
        self.setup = setup = self.stress_setup(material, ctx)
        self.arrays.update(setup.shared)
        for name, arr in setup.arrays.items():
            self.arrays[f"{PREFIX}.{name}"] = arr
        self.kernels = [k for k in setup.kernels if k.phase == "stress"]

    def step(self, F: np.ndarray, dt: float) -> float:
        """One update to F (n, 3, 3) over dt [s]; returns the stored energy [J]."""
        self.arrays["F"][:] = F
        e = 0.0
        for k in self.kernels:
            args = [dt if a == "dt" else 0.0 if a == "t" else self.arrays[resolve(PREFIX, a)]
                    for a in k.args]
            e += float(k.function(*args))
        return e

    @property
    def plastic_work(self) -> float:
        return float(self.arrays["energy"][4])

    def state(self) -> dict[str, np.ndarray]:
        return {k: v.copy() for k, v in self.arrays.items() if k.startswith(PREFIX + ".")}

    def restore(self, saved: dict[str, np.ndarray], energy: np.ndarray) -> None:
        for k, v in saved.items():
            self.arrays[k][...] = v
        self.arrays["energy"][:] = energy

    # what the 3D driver (testing/material3d.py) changes: the points, the arrays the update
    # reads besides F, and the material's method
    @staticmethod
    def lattice(n: int) -> LatticeData:
        return _points(n)

    @staticmethod
    def extra_arrays(n: int) -> dict:
        return {}

    @staticmethod
    def stress_setup(material, ctx):
        return material.stress_setup(ctx)

    def output_array(self, name: str):
        """(array, column) of a declared output field, or None."""
        if name not in self.setup.outputs:
            return None
        arr, col = self.setup.outputs[name][:2]
        return resolve(PREFIX, arr), col

    def output(self, name: str) -> np.ndarray | None:
        loc = self.output_array(name)
        if loc is None:
            return None
        a = self.arrays[loc[0]]
        return (a if loc[1] is None else a[:, loc[1]]).copy()


# ----------------------------------------------------------------------------- paths
def deformation_paths(seed: int, amplitude: float, n: int = N_ELEMENTS, steps: int = STEPS):
    """(steps, n, 3, 3) deformation gradients: I -> I + G1 -> I + G1/2 -> I + G2, piecewise
    linear, G random with Frobenius norm ``amplitude`` (in-plane 2x2 and hoop entries)."""
    rng = np.random.default_rng(seed)

    def G():
        g = np.zeros((n, 3, 3))
        g[:, :2, :2] = rng.standard_normal((n, 2, 2))
        g[:, 2, 2] = rng.standard_normal(n)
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


def rotation(theta) -> np.ndarray:
    """(n, 3, 3) in-plane rotations by the angles ``theta`` [rad] (hoop axis fixed)."""
    theta = np.atleast_1d(theta)
    Q = np.tile(np.eye(3), (theta.size, 1, 1))
    Q[:, 0, 0] = Q[:, 1, 1] = np.cos(theta)
    Q[:, 0, 1] = -np.sin(theta)
    Q[:, 1, 0] = np.sin(theta)
    return Q


def hencky(F: np.ndarray, K: float, mu: float):
    """Closed-form Hencky law: (P (n,3,3), sigma (n,4) = 00, 11, 01, tt, energy density)."""
    b = F @ np.swapaxes(F, 1, 2)
    w, V = np.linalg.eigh(b)
    e = 0.5 * np.log(w)
    tr = e.sum(axis=1)
    dev = e - tr[:, None] / 3.0
    t = K * tr[:, None] + 2.0 * mu * dev
    tau = np.einsum("nij,nj,nkj->nik", V, t, V)
    J = np.linalg.det(F)
    P = tau @ np.linalg.inv(np.swapaxes(F, 1, 2))
    sig = np.column_stack([tau[:, 0, 0], tau[:, 1, 1], tau[:, 0, 1], tau[:, 2, 2]]) / J[:, None]
    return P, sig, mu * (dev ** 2).sum(axis=1) + 0.5 * K * tr ** 2


def von_mises(tau4: np.ndarray) -> np.ndarray:
    """sqrt(3/2 dev tau : dev tau) of (n, 4) stresses (00, 11, 01, tt)."""
    p = (tau4[:, 0] + tau4[:, 1] + tau4[:, 3]) / 3.0
    s0, s1, s3 = tau4[:, 0] - p, tau4[:, 1] - p, tau4[:, 3] - p
    return np.sqrt(1.5 * (s0 * s0 + s1 * s1 + s3 * s3 + 2.0 * tau4[:, 2] ** 2))


def _settings(max_examples):
    return settings(max_examples=max_examples, deadline=None, database=None,
                    # one failure, as an AssertionError, not an ExceptionGroup of several
                    report_multiple_bugs=False,
                    suppress_health_check=[HealthCheck.too_slow])


def _rel(a, b, scale=None) -> float:
    scale = scale if scale is not None else max(float(np.abs(b).max()), 1e-300)
    return float(np.abs(a - b).max() / scale)


# ----------------------------------------------------------------------------- checks
def check_contract(material) -> None:
    bad = problems(type(material))
    assert not bad, "; ".join(bad)
    d = StressDriver(material)
    assert d.kernels, "stress_setup returned no kernel of phase 'stress'"
    for name in ("P", "sigma"):
        assert name in d.arrays, f"stress_setup must provide the shared array {name!r}"
    if material.yield_law().yields:
        assert d.output_array("plastic_strain") is not None, \
            "a yielding material must declare the output 'plastic_strain'"


def _elastic_paths(material, seed, amplitude):
    """Paths scaled so the von Mises stress stays below half the initial yield stress."""
    y0 = material.yield_law().yield_stress
    paths = deformation_paths(seed, amplitude)
    if not math.isfinite(y0):
        return paths
    K, mu = material.bulk_modulus, material.shear_modulus
    for _ in range(60):
        J = np.linalg.det(paths)
        q = max(float((von_mises(hencky(Fk, K, mu)[1]) * Jk).max())
                for Fk, Jk in zip(paths, J, strict=True))
        if q <= 0.5 * y0:
            return paths
        amplitude *= min(0.9, 0.45 * y0 / q)
        paths = deformation_paths(seed, amplitude)
    raise AssertionError("could not build a path below yield")


def check_elastic_exact(material, max_examples: int = 10) -> None:
    K, mu = material.bulk_modulus, material.shear_modulus

    @_settings(max_examples)
    @given(st.integers(0, 2 ** 31), st.floats(1e-4, 0.3), st.sampled_from(DTS))
    def run(seed, amplitude, dt):
        d = StressDriver(material)
        V = d.arrays["volume"]
        for F in _elastic_paths(material, seed, amplitude):
            e = d.step(F, dt)
            P, sig, w = hencky(F, K, mu)
            scale = float(np.abs(sig).max())
            assert _rel(d.arrays["sigma"], sig, scale) < ELASTIC_TOL, "Cauchy stress"
            assert _rel(d.arrays["P"], P) < ELASTIC_TOL, "first Piola-Kirchhoff stress"
            assert abs(e - float(V @ w)) <= ELASTIC_TOL * max(float(V @ w), 1e-300), \
                "stored energy"
            assert d.plastic_work == 0.0, "plastic work below yield"

    run()


def check_objectivity(material, max_examples: int = 10) -> None:
    @_settings(max_examples)
    @given(st.integers(0, 2 ** 31), st.floats(1e-3, 0.3), st.sampled_from(DTS),
           st.floats(-math.pi, math.pi))
    # a quarter turn at a moderate strain is always tried: small random angles alone can hide a
    # law that is objective only to first order in the rotation
    @example(seed=1, amplitude=0.1, dt=0.0, angle=0.5 * math.pi)
    def run(seed, amplitude, dt, angle):
        a, b = StressDriver(material), StressDriver(material)
        paths = deformation_paths(seed, amplitude)
        for k, F in enumerate(paths):
            Q = rotation(np.full(F.shape[0], angle * (k + 1) / len(paths)))
            ea, eb = a.step(F, dt), b.step(Q @ F, dt)
            s = a.arrays["sigma"]
            S = np.zeros((s.shape[0], 2, 2))
            S[:, 0, 0], S[:, 1, 1], S[:, 0, 1], S[:, 1, 0] = s[:, 0], s[:, 1], s[:, 2], s[:, 2]
            R = Q[:, :2, :2] @ S @ np.swapaxes(Q[:, :2, :2], 1, 2)
            sb = b.arrays["sigma"]
            scale = max(float(np.abs(s).max()), 1e-300)
            assert _rel(np.column_stack([sb[:, 0], sb[:, 1], sb[:, 2], sb[:, 3]]),
                        np.column_stack([R[:, 0, 0], R[:, 1, 1], R[:, 0, 1], s[:, 3]]),
                        scale) < OBJECTIVITY_TOL, "sigma does not rotate with Q"
            assert _rel(b.arrays["P"], Q @ a.arrays["P"]) < OBJECTIVITY_TOL, "P != Q P"
            for name, arr in a.state().items():
                other = b.arrays[name]
                assert np.abs(other - arr).max() <= OBJECTIVITY_TOL * max(
                    float(np.abs(arr).max()), 1.0), f"state {name} depends on the rotation"
            assert abs(ea - eb) <= OBJECTIVITY_TOL * max(abs(ea), 1e-300), "stored energy"
            assert abs(a.plastic_work - b.plastic_work) <= OBJECTIVITY_TOL * max(
                a.plastic_work, 1e-300), "plastic work"

    run()


def _yield_after(material, d, before, after, dt):
    loc = d.output_array("plastic_strain")
    fn = getattr(material, "yield_stress_after", None)
    if fn is not None:
        return np.asarray(fn(before[loc[0]], after[loc[0]], dt))
    lin = material.yield_law().linear_parameters()
    assert lin is not None, ("a material that is not linear hardening must provide "
                             "yield_stress_after(before, after, dt)")
    return lin[0] + lin[1] * after[loc[0]][:, loc[1]]


def _plastic_path_run(material, seed, amplitude, dt, each):
    """Drive a plastic path; ``each(d, before, after, wp_increment)`` after every update."""
    d = StressDriver(material)
    for F in deformation_paths(seed, amplitude):
        before, wp0 = d.state(), d.plastic_work
        d.step(F, dt)
        each(d, F, before, d.state(), d.plastic_work - wp0)
    assert d.plastic_work > 0.0, "the path never yielded (the check would be vacuous)"


def _yield_amplitudes(material):
    """Amplitudes from 3 to 100 yield strains (capped at 0.3): every path yields."""
    y0 = material.yield_law().yield_stress
    ey = y0 / material.youngs_modulus
    return st.floats(min(0.1, 3.0 * ey), min(0.3, 100.0 * ey))


def check_yield_surface(material, max_examples: int = 10) -> None:
    loc_eps = StressDriver(material).output_array("plastic_strain")

    @_settings(max_examples)
    @given(st.integers(0, 2 ** 31), _yield_amplitudes(material), st.sampled_from(DTS))
    def run(seed, amplitude, dt):
        def each(d, F, before, after, dwp):
            J = np.linalg.det(F)
            q = von_mises(d.arrays["sigma"] * J[:, None])
            sy = _yield_after(material, d, before, after, dt)
            deps = after[loc_eps[0]][:, loc_eps[1]] - before[loc_eps[0]][:, loc_eps[1]]
            flowed = deps > 0.0
            err = np.abs(q - sy) / sy
            assert np.all(err[flowed] < YIELD_TOL), \
                f"off the yield surface after the return map: |q - sigma_y|/sigma_y = " \
                f"{err[flowed].max():.3g}"
            assert np.all(q[~flowed] <= sy[~flowed] * (1.0 + YIELD_TOL)), \
                "an element outside the yield surface did not flow"

        _plastic_path_run(material, seed, amplitude, dt, each)

    run()


def check_dissipation(material, max_examples: int = 10) -> None:
    loc = StressDriver(material).output_array("plastic_strain")

    @_settings(max_examples)
    @given(st.integers(0, 2 ** 31), _yield_amplitudes(material), st.sampled_from(DTS))
    def run(seed, amplitude, dt):
        def each(d, F, before, after, dwp):
            assert dwp >= 0.0, f"negative plastic work increment {dwp:.3g} J"
            deps = after[loc[0]][:, loc[1]] - before[loc[0]][:, loc[1]]
            assert np.all(deps >= 0.0), "equivalent plastic strain decreased"
            assert (dwp > 0.0) == bool(np.any(deps > 0.0)), \
                "plastic work without plastic flow (or flow without work)"

        _plastic_path_run(material, seed, amplitude, dt, each)

    run()


def check_rate_independent_limit(material, max_examples: int = 10) -> None:
    reduced, equivalent = material.linear_hardening_limit()

    @_settings(max_examples)
    @given(st.integers(0, 2 ** 31), _yield_amplitudes(equivalent), st.sampled_from(DTS))
    def run(seed, amplitude, dt):
        a, b = StressDriver(reduced), StressDriver(equivalent)
        la, lb = a.output_array("plastic_strain"), b.output_array("plastic_strain")
        for F in deformation_paths(seed, amplitude):
            ea, eb = a.step(F, dt), b.step(F, dt)
            assert _rel(a.arrays["sigma"], b.arrays["sigma"]) < LIMIT_TOL, \
                f"stress differs from {equivalent.name!r} (dt = {dt:g} s)"
            assert _rel(a.arrays[la[0]][:, la[1]], b.arrays[lb[0]][:, lb[1]],
                        max(float(np.abs(b.arrays[lb[0]][:, lb[1]]).max()), 1e-12)) \
                < LIMIT_TOL, "plastic strain differs"
            assert abs(ea - eb) <= LIMIT_TOL * abs(eb), "stored energy differs"
            assert abs(a.plastic_work - b.plastic_work) <= LIMIT_TOL * max(
                b.plastic_work, 1e-300), "plastic work differs"

    run()


def check_adiabatic_heating(material, max_examples: int = 10) -> None:
    beta, cp, rho = material.taylor_quinney, material.heat_capacity, material.density
    loc_t = StressDriver(material).output_array("temperature")
    loc_e = StressDriver(material).output_array("plastic_strain")

    @_settings(max_examples)
    @given(st.integers(0, 2 ** 31), _yield_amplitudes(material), st.sampled_from(DTS))
    def run(seed, amplitude, dt):
        def each(d, F, before, after, dwp):
            dT = after[loc_t[0]][:, loc_t[1]] - before[loc_t[0]][:, loc_t[1]]
            deps = after[loc_e[0]][:, loc_e[1]] - before[loc_e[0]][:, loc_e[1]]
            V = d.arrays["volume"]
            heat = float(rho * cp * (V @ dT))
            # round-off of T_after - T_before: a few ulp of T
            ulp = 8.0 * np.finfo(float).eps * rho * cp * float(V @ np.abs(after[loc_t[0]][:,
                                                                                 loc_t[1]]))
            assert abs(heat - beta * dwp) <= HEAT_TOL * beta * dwp + ulp, \
                f"heat {heat:.6g} J != beta W_p {beta * dwp:.6g} J"
            assert np.all(dT >= 0.0), "an element cooled adiabatically"
            assert np.all(dT[deps == 0.0] == 0.0), "an element heated without plastic flow"

        _plastic_path_run(material, seed, amplitude, dt, each)

    run()


def material_checks(material, *, max_examples: int = 10):
    """The checks that apply to ``material`` (module docstring), as :class:`Check` records."""
    yield Check("contract", check_contract)
    yield Check("elastic-exact", check_elastic_exact, {"max_examples": max_examples})
    yield Check("objectivity", check_objectivity, {"max_examples": max_examples})
    if material.yield_law().yields:
        yield Check("yield-surface", check_yield_surface, {"max_examples": max_examples})
        yield Check("dissipation", check_dissipation, {"max_examples": max_examples})
    if material.linear_hardening_limit() is not None:
        yield Check("rate-independent-limit", check_rate_independent_limit,
                    {"max_examples": max_examples})
    if "temperature" in _outputs(material):
        yield Check("adiabatic-heating", check_adiabatic_heating, {"max_examples": max_examples})
    from .material3d import material_checks_3d  # the optional 3D update (stress_setup_3d)

    yield from material_checks_3d(material, max_examples=max_examples)


def _outputs(material) -> dict:
    return StressDriver(material, n=1).setup.outputs
