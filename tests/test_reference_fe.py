"""Physics tests for the axisymmetric FE reference solver (impactdem.reference).

Tolerances are stated next to each assertion with the measured value and the
reason for the band. Whole fast module: ~15 s on 2 cores incl. numba compile.
"""

import math

import numpy as np
import pytest

from impactdem.reference import FEConfig, build_mesh, lumped_mass, run_taylor_fe
from impactdem.reference import fe_axisym as fe

# Fine-mesh values of the default copper Taylor case (16x160, this method).
LF_FINE = 21.465e-3
RMAX_FINE = 7.344e-3


def _kernels_args():
    return fe._N, fe._DN_XI, fe._DN_ETA


def test_lumped_mass_is_exact_volume():
    """Row-sum 2 pi r-weighted mass integrates rho pi R^2 L exactly (2x2 Gauss, bilinear)."""
    r, z, conn = build_mesh(2e-3, 10e-3, 3, 7)
    m = lumped_mass(r, z, conn, 7800.0)
    assert m.sum() == pytest.approx(7800.0 * math.pi * 2e-3**2 * 10e-3, rel=1e-12)
    assert np.all(m > 0.0)  # axis nodes carry mass too (N_a r != 0 at the Gauss points)


@pytest.mark.parametrize("r0", [0.0, 1e-3])
def test_uniform_radial_expansion_elastic_then_plastic(r0):
    """v_r = rate r, v_z = 0 gives D = rate diag(1, 0, 1) (rr, zz, tt) exactly at each Gauss point.

    Elastic: sigma_rr = sigma_tt = 2(lam+mu) eps, sigma_zz = 2 lam eps (eps = log strain).
    Plastic: proportional deviatoric path, so radial return is exact:
    eps_p = (2 mu eps - sigma_y)/(3 mu + H), sigma_eq = sigma_y + H eps_p, p = 2 K eps.
    """
    cfg = FEConfig()
    lam, mu = cfg.lame
    sy, H = cfg.yield_stress, cfg.hardening_modulus
    r, z, conn = build_mesh(1e-3, 1e-3, 1, 1)
    r = r + r0
    sig = np.zeros((1, 4, 4))
    eps_p = np.zeros((1, 4))
    rate, dt, eps = 1e3, 1e-8, 0.0
    vz = np.zeros_like(r)
    for _ in range(1000):  # total log strain 1e-2 in each of rr, tt
        vr = rate * (r + 0.5 * dt * rate * r)  # exact linear field on the midpoint geometry
        rm = r + 0.5 * dt * vr
        fe._stress_update(rm, z, vr, vz, conn, sig, eps_p, *_kernels_args(), dt, lam, mu, sy, H)
        r = r + dt * vr
        eps += rate * dt
        if eps < 1e-3:  # still elastic (yield at 2 mu eps = sigma_y, eps ~ 4.6e-3)
            np.testing.assert_allclose(sig[0, :, 0], 2 * (lam + mu) * eps, rtol=1e-10)
            np.testing.assert_allclose(sig[0, :, 2], 2 * (lam + mu) * eps, rtol=1e-10)
            np.testing.assert_allclose(sig[0, :, 1], 2 * lam * eps, rtol=1e-10)
            np.testing.assert_allclose(sig[0, :, 3], 0.0, atol=1e-6 * sy)
    ep_exact = (2 * mu * eps - sy) / (3 * mu + H)
    np.testing.assert_allclose(eps_p[0], ep_exact, rtol=1e-9)
    s = sig[0]
    p = s[:, :3].mean(axis=1)
    q = np.sqrt(1.5 * ((s[:, :3] - p[:, None]) ** 2).sum(axis=1) + 3 * s[:, 3] ** 2)
    np.testing.assert_allclose(q, sy + H * ep_exact, rtol=1e-9)
    np.testing.assert_allclose(p, (lam + 2 * mu / 3) * 2 * eps, rtol=1e-9)


def test_internal_force_is_work_conjugate_to_mean_dilatation_rate():
    """-sum_a f_a.v_a = sum_g sigma:D_bar dV (hoop term and mean-dilatation B-bar are consistent).

    Random stresses/velocities on a distorted 3x3 mesh touching the axis; _stress_update with
    zero moduli and tiny dt returns sum sigma:D_bar dV dt. Agreement to round-off expected.
    """
    rng = np.random.default_rng(0)
    r, z, conn = build_mesh(1e-3, 1e-3, 3, 3)
    inner = (r > 0) & (r < 1e-3)
    r = r + np.where(inner, 5e-5 * rng.standard_normal(r.size), 0.0)
    z = z + 5e-5 * rng.standard_normal(r.size)
    sig = rng.standard_normal((conn.shape[0], 4, 4)) * 1e8
    vr = np.where(r == 0.0, 0.0, rng.standard_normal(r.size))
    vz = rng.standard_normal(r.size)
    fr, fz = np.zeros_like(r), np.zeros_like(r)
    fe._forces(r, z, conn, sig, *_kernels_args(), fr, fz)
    dt = 1e-15
    _, wint = fe._stress_update(
        r,
        z,
        vr,
        vz,
        conn,
        sig.copy(),
        np.zeros((conn.shape[0], 4)),
        *_kernels_args(),
        dt,
        0.0,
        0.0,
        np.inf,
        0.0,
    )
    assert -(fr @ vr + fz @ vz) == pytest.approx(wint / dt, rel=1e-9)


def test_elastic_bar_impact_contact_time_and_rebound():
    """Slender elastic bar (R/L = 1/40, nu = 0.2) on a rigid wall at 10 m/s.

    1-D theory: contact time 2L/c0, rebound velocity v0. Measured (2x80): contact time +0.9 %
    (lumped-mass chain dispersion + Pochhammer lateral inertia lengthen it slightly), rebound
    -2.0 % (KE left in trailing dispersive ringing: ~1.5 % of it from the discrete chain, which
    halves roughly per mesh doubling, ~0.5 % 3-D). Both within the 3 % bands.
    Energy: KE + W_e + W_wall conserved to 0.03 %; the kinematic clamp's first-touch loss
    (exactly 1/(2 n_axial) = 0.625 % of KE0) is a known lumped-mass artefact, so KE + W_e alone
    is still within 1 %.
    """
    cfg = FEConfig(
        radius_m=1e-3,
        length_m=40e-3,
        velocity_m_s=10.0,
        poisson_ratio=0.2,
        elastic=True,
        n_radial=2,
        n_axial=80,
        end_time=35e-6,
    )
    res = run_taylor_fe(cfg, n_frames=35)
    t_c = 2 * cfg.length_m / cfg.bar_wave_speed
    assert res.last_contact_time == pytest.approx(t_c, rel=0.03)
    assert res.mean_velocity_z[-1] == pytest.approx(cfg.velocity_m_s, rel=0.03)
    assert res.bottom_z_m > 0.0  # it has left the wall
    # L_f is the body's own length (the DEM's convention), not max z, which includes the gap
    assert res.length_m == pytest.approx(res.top_z_m - res.bottom_z_m, rel=1e-15)
    assert res.top_z_m - res.length_m == pytest.approx(res.bottom_z_m, rel=1e-12)
    # elastic and free again: the length rings about L0 with amplitude ~ v0/c0 L0 = 0.26 %
    assert res.length_m == pytest.approx(cfg.length_m, rel=0.004)
    assert np.max(np.abs(res.energy_error)) < 1e-3
    assert np.max(np.abs(res.work_error)) < 1e-3
    total = (res.kinetic + res.elastic) / res.kinetic0
    assert np.all(np.abs(total - 1.0) < 0.01)
    assert res.wall_loss[-1] / res.kinetic0 == pytest.approx(1 / (2 * cfg.n_axial), rel=1e-6)
    assert res.max_plastic_strain == 0.0


def test_coarse_taylor_bar_copper():
    """Default copper Taylor case on 6x60 against the 16x160 values of the same method.

    Measured 6x60: L_f = 21.473 mm, R_max = 7.250 mm, eps_p,max = 3.73 (8x80: 21.470/7.296;
    12x120: 21.467/7.327). L_f converges fast (band 0.05 mm); R_max converges from below as the
    mushroomed corner is resolved (band -0.15/+0.02 mm). Energy: KE0 = KE + W_e + W_p + W_wall to
    0.04 % (band 0.2 %); W_wall (clamp loss, first touch 1/(2 n_axial) plus corner nodes folding
    onto the wall) is 1.2x the first-touch value (band 1-1.5x).
    """
    cfg = FEConfig(n_radial=6, n_axial=60)
    res = run_taylor_fe(cfg, n_frames=10)
    assert res.length_m == pytest.approx(LF_FINE, abs=0.05e-3)
    assert RMAX_FINE - 0.15e-3 < res.max_radius_m < RMAX_FINE + 0.02e-3
    assert 3.0 < res.max_plastic_strain < 5.0
    assert np.max(np.abs(res.energy_error)) < 2e-3
    assert np.max(np.abs(res.work_error)) < 2e-3
    assert 1.0 < res.wall_loss[-1] / res.kinetic0 * 2 * cfg.n_axial < 1.5
    assert res.kinetic[-1] / res.kinetic0 < 0.01  # impact over: almost all KE dissipated
    assert res.plastic[-1] / res.kinetic0 > 0.97
    assert res.profile_r[0] == pytest.approx(res.max_radius_m, rel=0.02)  # bulge is at the wall


@pytest.mark.slow
def test_taylor_bar_8x80_reproduces_reference():
    """8x80 against the earlier independent implementation: 21.470 mm / 7.297 mm (band 0.05 mm)."""
    res = run_taylor_fe(FEConfig(n_radial=8, n_axial=80), n_frames=4)
    assert res.length_m == pytest.approx(21.470e-3, abs=0.05e-3)
    assert res.max_radius_m == pytest.approx(7.297e-3, abs=0.05e-3)
    assert res.max_plastic_strain == pytest.approx(4.06, abs=0.2)
