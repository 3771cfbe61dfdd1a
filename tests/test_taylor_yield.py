"""Taylor-test yield inference (issue 10 item 6): the 1D theory against the numbers of the
physics notes §6, the energy estimate against a profile with a known answer, and the engine's
own inverse fit recovering the yield stress of a simulated bar (sigma_y = 400 MPa known)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from impactdem.analysis import taylor_theory as tt
from impactdem.cli import main
from impactdem.config import load_scene
from impactdem.engine import Simulation
from impactdem.io import RunWriter
from impactdem.study.taylor_fit import undeformed_length

ROOT = Path(__file__).resolve().parents[1]
TAYLOR = ROOT / "examples" / "taylor_bar.toml"
RHO, V, L = 8930.0, 227.0, 32.4e-3


def _cli(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.mark.parametrize("Y, x_over_L, l1_mm, classical", [
    (300e6, 0.183, 18.28, 254e6), (400e6, 0.244, 20.79, 344e6), (500e6, 0.294, 22.53, 435e6)])
def test_full_theory_table_of_the_physics_notes(Y, x_over_L, l1_mm, classical):
    """Tolerances: half a unit of the last digit the notes quote (they round)."""
    p = tt.full_theory(Y, RHO, V, L)
    assert p.final_length_m * 1e3 == pytest.approx(l1_mm, abs=0.005)
    assert p.undeformed_length_m / L == pytest.approx(x_over_L, abs=0.0005)
    cl = tt.classical_taylor(p.final_length_m, p.undeformed_length_m, RHO, V, L)
    assert cl == pytest.approx(classical, abs=0.5e6)


@pytest.mark.parametrize("l1_mm, Y", [(21.00, 411e6), (21.47, 435e6), (21.7, 448e6)])
def test_full_theory_inversions(l1_mm, Y):
    assert tt.yield_from_final_length(l1_mm * 1e-3, RHO, V, L) == pytest.approx(Y, abs=0.5e6)


def test_classical_on_the_reference_fe_result():
    assert tt.classical_taylor(21.47e-3, 8.86e-3, RHO, V, L) == pytest.approx(382e6, abs=0.5e6)


def test_theory_consistency():
    """The jump condition holds for e(alpha); forward then inverse returns Y (to the 1e-12
    bisection); L1 rises with Y; the closed-form ln(L/X) equals the integral of d alpha/(2e)."""
    a = np.linspace(0.01, 3.0, 50)
    e = tt.front_strain(a)
    np.testing.assert_allclose(e ** 2 / (1 - e), a, rtol=1e-12)
    for Y in (150e6, 400e6, 1.2e9):
        p = tt.full_theory(Y, RHO, V, L)
        assert tt.yield_from_final_length(p.final_length_m, RHO, V, L) == pytest.approx(
            Y, rel=1e-9)
    L1 = [tt.full_theory(Y, RHO, V, L).final_length_m for Y in np.linspace(2e8, 9e8, 8)]
    assert np.all(np.diff(L1) > 0)
    a0 = RHO * V ** 2 / 400e6  # midpoint rule in s = sqrt(alpha), integrand 1 / e(alpha) * s
    s = (np.arange(200_000) + 0.5) * math.sqrt(a0) / 200_000
    integral = float(np.sum(s / tt.front_strain(s * s))) * math.sqrt(a0) / 200_000
    assert math.log(L / tt.full_theory(400e6, RHO, V, L).undeformed_length_m) == \
        pytest.approx(integral, rel=1e-8)


def test_energy_profile_exact_on_a_uniform_bulge():
    """A profile r = k R0 over a length l: slice strain 2 ln k everywhere, so
    Y = (KE0 - H/2 eps^2 V) / (eps V) with V = pi (k R0)^2 l, exactly (trapezoid rule)."""
    R0, k, ell = 3.2e-3, 1.4, 15e-3
    z = np.linspace(0.0, ell, 31)
    r = np.full_like(z, k * R0)
    eps, vol = 2 * math.log(k), math.pi * (k * R0) ** 2 * ell
    ke0 = 0.5 * RHO * math.pi * R0 ** 2 * L * V ** 2
    assert tt.energy_profile(z, r, R0, RHO, V, L) == pytest.approx(ke0 / (eps * vol), rel=1e-12)
    H = 100e6
    assert tt.energy_profile(z, r, R0, RHO, V, L, H) == pytest.approx(
        (ke0 - 0.5 * H * eps ** 2 * vol) / (eps * vol), rel=1e-12)


def test_undeformed_length_from_a_profile():
    """Bulge below z = 12 mm, undeformed (r = r_rear) above: X = L_f - 12 mm when the slice
    strain reaches the threshold exactly at 12 mm (linear crossing between profile points)."""
    z = np.linspace(0.0, 20e-3, 21)
    r = np.where(z <= 12e-3, 3.2e-3 * np.exp(0.5 * 0.01 * (1 + (12e-3 - z) / 1e-3)), 3.2e-3)
    r[z == 12e-3] = 3.2e-3 * math.exp(0.005)  # eps = 0.01 exactly at 12 mm
    assert undeformed_length(z, r, 20e-3, 0.01) == pytest.approx(8e-3, abs=1e-12)


def test_cli_from_measurements_and_refusals():
    r = _cli("taylor-yield", "--length", L, "--radius", 3.2e-3, "--density", RHO, "--velocity",
             V, "--final-length", 21.47e-3, "--undeformed-length", 8.86e-3)
    assert r.exit_code == 0, r.output
    assert "| full 1D theory from L_f | 435.3 |" in r.output
    assert "| classical Taylor formula (L_f, X) | 382.2 |" in r.output
    assert "spread (max - min) / mean: 13.0 %" in r.output
    r = _cli("taylor-yield", "--length", L, "--radius", 3.2e-3, "--density", RHO)
    assert r.exit_code == 2 and "--velocity" in r.output and "--final-length" in r.output
    r = _cli("taylor-yield", "--length", L, "--radius", 3.2e-3, "--density", RHO, "--velocity",
             V, "--final-length", 40e-3)
    assert r.exit_code == 2 and "--final-length" in r.output
    r = _cli("taylor-yield", "--length", L, "--radius", 3.2e-3, "--density", RHO, "--velocity",
             V, "--final-length", 21e-3, "--fit")
    assert r.exit_code == 2 and "--scene" in r.output


def _measured_bar(path, K):
    sim = Simulation(load_scene(TAYLOR, [f"lattice.elements_across={K}", "output.frames=4",
                                         "output.interval=0.0"]))
    with RunWriter(path, sim) as w:
        s = sim.run(writer=w)
        w.set_attrs(status="complete", **{f"summary_{k}": v for k, v in s.items()
                                           if isinstance(v, int | float)})
    return path


def _fit_row(text):
    row = [ln for ln in text.splitlines() if ln.startswith("| engine fit")]
    assert row, text
    return float(row[0].split("|")[2]) * 1e6


def test_engine_fit_recovers_the_yield_stress(tmp_path):
    """The bar simulated at K = 6 (sigma_y = 400 MPa) is 'measured'; the engine is fitted at
    the coarser K = 4 (2 workers), so the fit also carries the resolution difference (L_f
    21.65 vs 21.72 mm, ~0.8 % in Y). Acceptance 3 % (issue 10)."""
    run = _measured_bar(tmp_path / "bar.nc", 6)
    r = _cli("taylor-yield", "--run", run, "--fit", "--set", "lattice.elements_across=4",
             "--set", "output.frames=2", "--set", "output.interval=0.0", "--workers", 2,
             "--threads-per-worker", 1, "-o", tmp_path / "fit", "--no-progress")
    assert r.exit_code == 0, r.output
    Y = _fit_row(r.output)
    assert Y == pytest.approx(400e6, rel=0.03)
    # the 1D estimators are what they are: off by 9-16 %; the fit is the one within 3 %
    assert "| full 1D theory from L_f |" in r.output
    assert (tmp_path / "fit" / "taylor_yield.md").is_file()
    assert len(list((tmp_path / "fit" / "fit").glob("fit_r*_*.nc"))) >= 6


@pytest.mark.slow
def test_engine_fit_validation_of_docs(tmp_path):
    """docs/validation.md: the K = 16 bar (the example scene, ~25 s) fitted at K = 8."""
    run = _measured_bar(tmp_path / "bar16.nc", 16)
    r = _cli("taylor-yield", "--run", run, "--fit", "--set", "lattice.elements_across=8",
             "-o", tmp_path / "fit", "--no-progress")
    assert r.exit_code == 0, r.output
    assert _fit_row(r.output) == pytest.approx(400e6, rel=0.03)


def test_engine_fit_of_yield_and_hardening(tmp_path):
    """--fit-hardening: sigma_y and E_t from L_f and R_max together, started 10 % and 120 % off
    (full-theory Y, E_t = Y/2). Same resolution as the 'measured' bar (K = 4), so the answer
    is known exactly: 400 and 100 MPa within 1 % and 3 % (the Newton steps stop at 0.2 %; E_t
    is the weaker-determined parameter, d R_max / d ln E_t = -1.1 mm against -2.8 for Y)."""
    run = _measured_bar(tmp_path / "bar4.nc", 4)
    r = _cli("taylor-yield", "--run", run, "--fit-hardening", "--set",
             "lattice.elements_across=4", "--set", "output.frames=2", "--set",
             "output.interval=0.0", "-o", tmp_path / "fitH", "--no-progress")
    assert r.exit_code == 0, r.output
    row = [ln for ln in r.output.splitlines() if ln.startswith("| engine fit with E_t")]
    assert row, r.output
    assert float(row[0].split("|")[2]) * 1e6 == pytest.approx(400e6, rel=0.01)
    Et = float(row[0].split("E_t = ")[1].split(" MPa")[0]) * 1e6
    assert Et == pytest.approx(100e6, rel=0.03)
    assert "NOT converged" not in row[0]
