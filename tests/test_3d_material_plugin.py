"""Plugin materials in 3D (issue 13): the Johnson-Cook 3D update (plugins/impactdem-johnson-cook,
kernel3d.py) against the built-in Hencky J2, its rate factor in uniaxial stress, the 3D
conformance kit (testing/material3d.py) on the built-ins and the plugin, and the kit catching
planted bugs.

Tolerances: the Johnson-Cook return map converges to 1e-11 of q (kernel.REL_TOL), so its
linear-hardening limit matches the closed-form J2 return to ~1e-11 of the stress (asserted
1e-10); in steady perfectly plastic uniaxial flow the plastic rate equals the applied log-strain
rate exactly (the elastic strain no longer changes), so the Kirchhoff stress is
A (1 + C ln(rate/eps0_dot)) to the return-map tolerance (asserted 1e-8 relative).
"""

import math

import attrs
import numpy as np
import pytest
from numba import njit

pytest.importorskip("impactdem_johnson_cook")
from impactdem_johnson_cook import CowperSymonds, JohnsonCook  # noqa: E402

from impactdem.analysis import scenes, three_d  # noqa: E402
from impactdem.errors import ModelError  # noqa: E402
from impactdem.interfaces import Kernel  # noqa: E402
from impactdem.models.materials import Elastic, J2LinearHardening  # noqa: E402
from impactdem.models.materials3d import builtin_stress_setup_3d  # noqa: E402
from impactdem.models.plasticity3d import j2_hencky_stress3  # noqa: E402
from impactdem.testing.material3d import (  # noqa: E402
    StressDriver3D,
    check_objectivity_3d,
    check_uniaxial_yield_3d,
    deformation_paths3,
    material_checks_3d,
    uniaxial_stress_path,
)

COPPER = JohnsonCook(density=8960.0, youngs_modulus=124e9, poisson_ratio=0.34)


def _reduced(m=1.09):
    jc = attrs.evolve(COPPER, n=1.0, C=0.0, taylor_quinney=0.0, m=m)
    j2 = J2LinearHardening(density=jc.density, youngs_modulus=jc.youngs_modulus,
                           poisson_ratio=jc.poisson_ratio, yield_stress=jc.A,
                           plastic_modulus=jc.B)
    return jc, j2


@pytest.mark.parametrize("dt", [0.0, 1e-8])
def test_johnson_cook_3d_with_c0_and_no_heating_is_hencky_j2(dt):
    """C = 0, n = 1, beta = 0 (no heating, so no thermal softening at T_room): the 3D JC update
    is the built-in 3D J2 update to the return-map tolerance, on paths to 30 % strain."""
    jc, j2 = _reduced()
    a, b = StressDriver3D(jc), StressDriver3D(j2)
    worst, flowed = 0.0, 0.0
    for F in deformation_paths3(4, 0.3):
        ea, eb = a.step(F, dt), b.step(F, dt)
        worst = max(worst, float(np.abs(a.arrays["sigma"] - b.arrays["sigma"]).max()
                                 / np.abs(b.arrays["sigma"]).max()), abs(ea - eb) / abs(eb))
        eps_a = a.output("plastic_strain")
        eps_b = b.output("plastic_strain")
        assert np.abs(eps_a - eps_b).max() <= 1e-10 * max(eps_b.max(), 1e-12)
        flowed = max(flowed, float(eps_b.max()))
    assert flowed > 0.05  # the path is well into the plastic range
    assert worst <= 1e-10
    assert a.plastic_work == pytest.approx(b.plastic_work, rel=1e-10)


def test_johnson_cook_3d_rate_factor_in_uniaxial_stress():
    """Perfectly plastic JC (B = 0, C = 0.05, no heating) in 3D uniaxial stress along a random
    axis at log-strain rates 1e2 and 1e4 /s: in steady flow the axial Kirchhoff stress is
    A (1 + C ln(rate / eps0_dot)) at both rates, and their ratio shows the rate factor."""
    jc = attrs.evolve(COPPER, B=0.0, C=0.05, taylor_quinney=0.0)
    ey = jc.A / jc.youngs_modulus
    out = {}
    for rate in (1e2, 1e4):
        steps = 60
        strain = 6.0 * ey
        r = uniaxial_stress_path(jc, strain, steps, dt=strain / steps / rate)
        assert r["eps_p"][-1].min() > 3.0 * ey
        expect = jc.A * (1.0 + jc.C * math.log(rate / jc.reference_strain_rate))
        assert np.abs(r["tau"][-10:] / expect - 1.0).max() <= 1e-8
        out[rate] = float(r["tau"][-1].mean())
    ratio = out[1e4] / out[1e2]
    assert ratio == pytest.approx((1 + 0.05 * math.log(1e4)) / (1 + 0.05 * math.log(1e2)),
                                  rel=1e-8)
    assert ratio > 1.15  # the effect is large against the tolerance
    # dt = 0: the rate-independent limit, the quasi-static A
    r0 = uniaxial_stress_path(jc, 6.0 * ey, 60, dt=0.0)
    assert np.abs(r0["tau"][-10:] / jc.A - 1.0).max() <= 1e-8


def test_johnson_cook_3d_thermal_softening_lowers_the_flow_stress():
    """Perfectly plastic JC with heating (beta 0.9, C = 0) to 30 % in 3D uniaxial stress: the
    temperature rises by beta W_p / (rho c_p) and the flow stress is A (1 - T*^m) at the
    temperature of the step's start (the staggered scheme), below the isothermal A."""
    hot = attrs.evolve(COPPER, B=0.0, C=0.0, taylor_quinney=0.9)
    r = uniaxial_stress_path(hot, 0.3, 200)
    T = r["temperature"]
    ts = (T[-2] - hot.room_temperature) / (hot.melting_temperature - hot.room_temperature)
    expect = hot.A * (1.0 - ts ** hot.m)
    assert np.abs(r["tau"][-1] / expect - 1.0).max() <= 1e-8
    assert T[-1].min() > hot.room_temperature + 5.0  # ~7 K at 0.3 plastic strain
    wp = hot.A * r["eps_p"][-1]  # W_p per volume, upper bound (the flow stress fell)
    assert np.all(T[-1] - hot.room_temperature <= 0.9 * wp / (hot.density * hot.heat_capacity))
    assert r["tau"][-1].max() < 0.998 * hot.A  # 0.42 % softer after ~7 K


@pytest.mark.parametrize("material", [
    Elastic(density=1000.0, youngs_modulus=1e9, poisson_ratio=0.49),
    *J2LinearHardening.conformance_examples(),
    *JohnsonCook.conformance_examples(),
    *CowperSymonds.conformance_examples()], ids=lambda m: m.name)
def test_the_3d_kit_passes_on_built_ins_and_plugins(material):
    checks = list(material_checks_3d(material, max_examples=5))
    assert {"contract-3d", "elastic-limit-3d", "objectivity-3d"} <= {c.name for c in checks}
    for check in checks:
        check(material)


# ------------------------------------------------------------------ planted bugs
@njit
def _sym_p_as_sigma(F, volume, flag, P, sigma, state, energy, params):
    """Planted bug: the Cauchy stress taken as sym(P) (not P F^T / J): not objective."""
    e = j2_hencky_stress3(F, volume, flag, P, sigma, state, energy, params)
    for i in range(F.shape[0]):
        sigma[i, 0], sigma[i, 1], sigma[i, 2] = P[i, 0, 0], P[i, 1, 1], P[i, 2, 2]
        sigma[i, 3] = 0.5 * (P[i, 0, 1] + P[i, 1, 0])
        sigma[i, 4] = 0.5 * (P[i, 1, 2] + P[i, 2, 1])
        sigma[i, 5] = 0.5 * (P[i, 0, 2] + P[i, 2, 0])
    return e


@attrs.frozen
class _NotObjective(J2LinearHardening):
    name = "planted-sym-p"

    def stress_setup_3d(self, ctx):
        s = builtin_stress_setup_3d(self, ctx)
        s.kernels = [attrs.evolve(s.kernels[0], function=_sym_p_as_sigma)]
        return s


@attrs.frozen
class _YieldTooHigh(J2LinearHardening):
    """Planted bug: the 3D update's initial yield stress sqrt(3/2) too high (the von Mises
    factor applied twice): it yields 22 % late in uniaxial stress."""

    name = "planted-late-yield"

    def stress_setup_3d(self, ctx):
        s = builtin_stress_setup_3d(self, ctx)
        s.arrays["params"][2] *= math.sqrt(1.5)
        return s


def _material(cls):
    return cls(density=8930.0, youngs_modulus=117e9, poisson_ratio=0.35, yield_stress=400e6,
               tangent_modulus=100e6)


def test_the_kit_catches_a_non_objective_cauchy_stress():
    with pytest.raises(AssertionError, match="sigma does not rotate"):
        check_objectivity_3d(_material(_NotObjective), max_examples=5)
    check_objectivity_3d(_material(J2LinearHardening), max_examples=5)


def test_the_kit_catches_a_yield_stress_off_by_22_percent():
    with pytest.raises(AssertionError, match="yield onset|off the flow stress"):
        check_uniaxial_yield_3d(_material(_YieldTooHigh))
    check_uniaxial_yield_3d(_material(J2LinearHardening))


def test_mls_stress_3d_refuses_a_material_without_a_3d_update():
    sim = scenes.make(three_d.box_scene("mls-stress-3d", 0.3, size=(1, 1, 1)))
    scene = attrs.evolve(sim.scene, material=_No3D(density=1000.0, youngs_modulus=1e9,
                                                   poisson_ratio=0.3))
    with pytest.raises(ModelError, match="'no-3d' has no method stress_setup_3d"):
        sim.scene.link_law.validate(scene)


@attrs.frozen
class _No3D(Elastic):
    name = "no-3d"
    stress_setup_3d = None


def test_kernel_of_the_planted_material_is_used():
    """The planted bugs really go through the kit's driver (not the built-in kernel)."""
    d = StressDriver3D(_material(_NotObjective))
    assert isinstance(d.kernels[0], Kernel) and d.kernels[0].function is _sym_p_as_sigma


def _quarter_bar(material: dict) -> dict:
    """The coarsest quarter Taylor bar of benchmarks/quarter_bar_3d.py (N = 4, 349 elements)."""
    R0, L0 = 3.2e-3, 32.4e-3
    return {"name": "jc3d", "body": {"shape": "cylinder-3d", "radius": R0, "length": L0,
                                     "symmetry": ["x", "y"], "velocity": [0.0, 0.0, -227.0]},
            "lattice": {"model": "fcc", "elements_across": 4},
            "material": material, "strain_recovery": {"model": "least-squares-3d"},
            "link_law": {"model": "mls-stress-3d"},
            "boundary": [{"model": "symmetry-plane", "axis": "x"},
                         {"model": "symmetry-plane", "axis": "y"},
                         {"model": "rigid-wall-3d", "axis": "z", "position": 0.0}],
            "time": {"end": 80e-6, "safety_factor": 0.5}, "output": {"frames": 1},
            "health": {"inversion": "off"}}


def test_johnson_cook_through_the_engine_in_3d_reduces_to_j2():
    """The quarter Taylor bar (N = 4) through mls-stress-3d for 400 steps (14 us, the impact
    face well plastic): JC with C = 0, n = 1, no heating follows the j2-linear-hardening run to
    1e-9 of the displacement (measured 2e-12: the return-map tolerance through 400 steps), and
    the plugin's outputs (temperature, plastic strain rate) are booked on the link law."""
    base = {"density": 8960.0, "youngs_modulus": 124e9, "poisson_ratio": 0.34}
    jc = scenes.make(_quarter_bar({"model": "johnson-cook", **base, "A": 90e6, "B": 292e6,
                                   "n": 1.0, "C": 0.0, "taylor_quinney": 0.0}))
    j2 = scenes.make(_quarter_bar({"model": "j2-linear-hardening", **base,
                                   "yield_stress": 90e6, "plastic_modulus": 292e6}))
    dt = min(jc.dt, j2.dt)
    jc.advance(400, dt)
    j2.advance(400, dt)
    u = np.abs(j2.arrays["x"] - j2.arrays["X"]).max()
    assert np.abs(jc.arrays["x"] - j2.arrays["x"]).max() <= 1e-9 * u
    eps = jc.arrays[jc.outputs["plastic_strain"][0]][:, jc.outputs["plastic_strain"][1]]
    assert eps.max() > 0.05
    for name in ("temperature", "plastic_strain_rate", "stress"):
        assert jc.outputs[name][0].startswith("link_law.")
