"""The Johnson-Cook plugin package (plugins/impactdem-johnson-cook): registration through its
entry point only, the rate-dependent return map against an independent ODE solution, the dt = 0
(time-step calibration) limit, refusals by the linear-hardening link laws, and a short Taylor bar.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import attrs
import numpy as np
import pytest
from impactdem_johnson_cook import CowperSymonds, JohnsonCook
from scipy.optimize import brentq

from impactdem.analysis import scenes
from impactdem.errors import ModelError
from impactdem.models.materials import J2LinearHardening
from impactdem.plugins import get_plugins
from impactdem.testing.material import StressDriver

ROOT = Path(__file__).resolve().parents[1]
COPPER = JohnsonCook(density=8960.0, youngs_modulus=124e9, poisson_ratio=0.34)


def test_found_through_its_entry_point_and_never_imported_by_the_core():
    entry = get_plugins().registry.get("material", "johnson-cook")
    assert entry.cls is JohnsonCook and entry.plugin == "johnson-cook"
    assert get_plugins().registry.get("material", "cowper-symonds").cls is CowperSymonds
    code = ("import sys, impactdem, impactdem.engine, impactdem.config, impactdem.testing, "
            "impactdem.reference, impactdem.cli; "
            "assert 'impactdem_johnson_cook' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)
    hits = [p for p in (ROOT / "src").rglob("*.py") if "impactdem_johnson_cook" in p.read_text()]
    assert hits == []


# ----------------------------------------------------------------------------- uniaxial ODE
def _jc_flow(m: JohnsonCook, eps, rate, T):
    """Johnson-Cook flow stress, written out independently of the plugin's kernel."""
    static = m.A + m.B * max(eps, 0.0) ** m.n
    fr = 1.0 + m.C * math.log(rate / m.reference_strain_rate) \
        if rate > m.reference_strain_rate else 1.0
    ts = min(max((T - m.room_temperature) / (m.melting_temperature - m.room_temperature), 0), 1)
    return static * fr * (1.0 - ts ** m.m)


def _scalar_uniaxial(m: JohnsonCook, rate: float, strain: float, h: float):
    """Independent scalar integration of isochoric uniaxial stretch at constant log strain rate:
    q = 3 mu (eps - eps_p), backward Euler on the plastic strain (brentq on the increment, the
    rate factor from the increment / h), heating dT = beta q d eps_p / (rho c_p)."""
    mu = m.shear_modulus
    eps_p, T = 0.0, m.room_temperature
    for k in range(1, int(round(strain / rate / h)) + 1):
        q_trial = 3.0 * mu * (rate * k * h - eps_p)
        if q_trial <= _jc_flow(m, eps_p, 0.0, T):
            continue
        def residual(x, q_trial=q_trial, eps_p=eps_p, T=T):
            return q_trial - 3.0 * mu * x - _jc_flow(m, eps_p + x, x / h, T)

        d = brentq(residual, 0.0, q_trial / (3.0 * mu), xtol=1e-16, rtol=1e-14)
        q = q_trial - 3.0 * mu * d
        T += m.taylor_quinney * q * d / (m.density * m.heat_capacity)
        eps_p += d
    return 3.0 * mu * (strain - eps_p), eps_p, T


def _kernel_uniaxial(m, rate: float, strain: float, dt: float):
    d = StressDriver(m, n=1)
    steps = int(round(strain / rate / dt))
    for k in range(1, steps + 1):
        e = rate * k * dt
        d.step(np.diag([math.exp(e), math.exp(-0.5 * e), math.exp(-0.5 * e)])[None], dt)
    s = d.arrays["sigma"][0]
    J = 1.0
    q = J * abs(s[0] - s[1])
    st = d.arrays["material.state"][0]
    return q, st[4], st[5]


@pytest.mark.parametrize("rate", [1e2, 1e4])
def test_return_map_converges_to_the_uniaxial_solution(rate):
    """The 3D kernel on an isochoric uniaxial path (5e-5 strain per step: the Taylor bar's
    dt = 4 ns at 1e4 1/s) against an independent scalar integration with 10x smaller steps, at
    30 % strain: stress, plastic strain and temperature rise within 1e-4 (measured 3e-6, 3e-8,
    6e-6: the backward-Euler rate and the staggered temperature are first order in dt)."""
    strain, dt = 0.3, 5e-5 / rate
    q, eps_p, T = _kernel_uniaxial(COPPER, rate, strain, dt)
    q_ref, eps_ref, T_ref = _scalar_uniaxial(COPPER, rate, strain, dt / 10)
    assert q == pytest.approx(q_ref, rel=1e-4)
    assert eps_p == pytest.approx(eps_ref, rel=1e-4)
    assert T - 298.0 == pytest.approx(T_ref - 298.0, rel=1e-4)
    assert T > 315.0  # ~ beta int q d eps_p /(rho c_p) ~ 0.9 * 0.3 * 300 MPa / 3.4 MJ/m^3/K


def test_rate_and_heating_change_the_flow_stress_as_the_law_says():
    """At 30 % strain: going from 1e2 to 1e4 1/s raises the flow stress by the JC rate factor
    (1 + C ln 1e4)/(1 + C ln 1e2) = 1.0978 (no heating), and adiabatic heating softens it by
    (1 - T*^m) (~1.5 % for the ~23 K rise); both after correcting for the slightly different
    plastic strain, within 2e-3 (the plastic rate lags the applied rate by < 1e-3)."""
    cold = attrs.evolve(COPPER, taylor_quinney=0.0)
    q_slow, e_slow, _ = _kernel_uniaxial(cold, 1e2, 0.3, 5e-7)
    q_fast, e_fast, T_fast = _kernel_uniaxial(cold, 1e4, 0.3, 5e-9)
    assert T_fast == 298.0
    static = (COPPER.A + COPPER.B * e_fast ** COPPER.n) / (COPPER.A + COPPER.B * e_slow ** COPPER.n)
    factor = (1 + COPPER.C * math.log(1e4)) / (1 + COPPER.C * math.log(1e2))
    assert q_fast / q_slow == pytest.approx(factor * static, rel=2e-3)
    q_hot, e_hot, T_hot = _kernel_uniaxial(COPPER, 1e4, 0.3, 5e-9)
    t_star = (T_hot - 298.0) / (1356.0 - 298.0)
    static = (COPPER.A + COPPER.B * e_hot ** COPPER.n) / (COPPER.A + COPPER.B * e_fast ** COPPER.n)
    assert T_hot > 315.0
    assert q_hot / q_fast == pytest.approx((1.0 - t_star ** COPPER.m) * static, rel=2e-3)


def test_zero_time_step_is_the_rate_independent_limit():
    """The engine calibrates the time step with dt = 0: the update is then the C = 0 update
    (rate factor 1), finite, to round-off."""
    F = np.diag([1.05, 0.97, 0.98])[None]
    a, b = StressDriver(COPPER, n=1), StressDriver(attrs.evolve(COPPER, C=0.0), n=1)
    a.step(F, 0.0)
    b.step(F, 0.0)
    assert np.all(np.isfinite(a.arrays["sigma"]))
    np.testing.assert_allclose(a.arrays["sigma"], b.arrays["sigma"], rtol=1e-12)
    assert a.arrays["material.state"][0, 6] == 0.0  # no rate recorded


def test_yield_law_answers_what_the_law_is():
    assert COPPER.yield_law().kind == "other"
    assert "rate" in COPPER.yield_law().reason
    lin = attrs.evolve(COPPER, C=0.0, n=1.0, taylor_quinney=0.0)
    assert lin.yield_law().linear_parameters() == (90e6, 292e6)
    reduced, equivalent = COPPER.linear_hardening_limit()
    assert isinstance(equivalent, J2LinearHardening) and equivalent.hardening_modulus == 292e6
    cs = CowperSymonds(density=7850.0, youngs_modulus=210e9, poisson_ratio=0.3,
                       yield_stress=250e6)
    assert cs.yield_law().kind == "other"
    assert attrs.evolve(cs, D=math.inf).yield_law().kind == "linear"


@pytest.mark.parametrize("law", ["paper", "mls-shear"])
def test_linear_hardening_link_laws_refuse_johnson_cook_with_the_reason(law):
    material = {"model": "johnson-cook", "density": 8960.0, "youngs_modulus": 124e9}
    with pytest.raises(ModelError, match="not a linear isotropic-hardening law .*Johnson-Cook"):
        scenes.make(scenes.patch(law, 0.2, across=4, rows=2, material=material))
    # reduced to linear hardening (C = 0, n = 1, no heating) it is accepted
    material.update(C=0.0, n=1.0, taylor_quinney=0.0)
    sim = scenes.make(scenes.patch(law, 0.2, across=4, rows=2, material=material))
    assert sim.dt > 0


def test_taylor_bar_runs_heats_the_impact_face_and_writes_temperature(tmp_path):
    """Coarse JC Taylor bar (K = 6, 20 us): finite, energy balanced within 1 %, the impact face
    is the hottest and most strained region, the rear stays at room temperature, and the
    temperature field is in the netCDF file with units K."""
    import impactdem
    from impactdem.config import load_scene
    from impactdem.engine import Simulation
    from impactdem.io.netcdf import RunWriter

    scene = load_scene(ROOT / "plugins/impactdem-johnson-cook/examples/taylor_bar_jc.toml",
                       ["lattice.elements_across=6", "time.end=20e-6", "output.frames=4",
                        f"output.path={tmp_path / 'jc.nc'}"])
    sim = Simulation(scene)
    with RunWriter(tmp_path / "jc.nc", sim) as w:
        s = sim.run(writer=w)
    assert abs(s["energy_balance_error"]) < 0.01
    T = sim.output_field("temperature")
    z0 = sim.arrays["X"][:, 1]
    assert T[z0 < 2e-3].max() == T.max() > 400.0
    assert np.all(T[z0 > 0.8 * 32.4e-3] < 298.0 + 1.0)
    ds = impactdem.open_run(tmp_path / "jc.nc")
    assert ds["temperature"].attrs["units"] == "K"
    assert float(ds["temperature"].isel(time=-1).max()) == pytest.approx(T.max())
