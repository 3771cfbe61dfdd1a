"""Alumina post-compressive-failure fragmentation (issue 8, docs/validation.md §11): coarse
plane-strain runs (R = 0.25 mm, 5 x 10 mm section, ~5 s each) and the fragment-size theory."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

from impactdem.analysis import pcff
from impactdem.analysis.pcff_scene import PCFFConfig, pcff_scene, run_to_file

COARSE = dict(section_radius=0.25e-3, end_strain=1.2)


@pytest.fixture(scope="module")
def crushing_path(tmp_path_factory):
    """sigma_t = sigma_c, no scatter: the first failure is the element criterion."""
    path = tmp_path_factory.mktemp("pcff") / "crush.nc"
    run_to_file(pcff_scene(PCFFConfig(tensile_strength=2.5e9, weibull_modulus=0.0, **COARSE)),
                path)
    return path


@pytest.fixture(scope="module")
def crushing_run(crushing_path):
    ds = xr.open_dataset(crushing_path)
    yield ds, pcff.summary(ds)
    ds.close()


@pytest.fixture(scope="module")
def splitting_run(tmp_path_factory):
    """The study's strengths (sigma_t 300 MPa, Weibull m = 10, sigma_c 2.5 GPa)."""
    path = tmp_path_factory.mktemp("pcff") / "split.nc"
    run_to_file(pcff_scene(PCFFConfig(**COARSE)), path)
    ds = xr.open_dataset(path)
    yield ds, pcff.summary(ds)
    ds.close()


def test_peak_strength_within_band_of_sigma_c(crushing_run):
    """The element criterion fires at sigma_c in a uniform state; the lattice's end and surface
    rows raise the local stress by 3-11 % (docs/validation.md §10.1), and the nominal stress is
    read from the boundary work rate between frames 0.25 us apart (< 1 %): band [0.85, 1.0]."""
    _, s = crushing_run
    ratio = s["peak"]["stress"] / s["sigma_c"]
    assert 0.85 <= ratio <= 1.0, ratio
    assert s["sequence"]["first_mode"] == "compression"


def test_quasi_static_before_the_first_break(crushing_run):
    """Kinetic / elastic energy below 1e-3 over the loading above half the peak (the affine
    velocity field of the platen alone gives (1/3) (H / (c_0 t))^2 ~ 2e-4 there)."""
    _, s = crushing_run
    assert s["peak"]["ke_over_elastic_intact"] < 1e-3
    assert s["energy"]["end"]["fracture"] > 0.0


def test_fragments_after_the_peak_and_masses_sum(crushing_run):
    """After the load drop the section is in pieces (one element is the smallest piece); the
    fragment masses sum to the specimen mass (summation rounding)."""
    ds, s = crushing_run
    f = s["fragments"]
    assert s["burst"]["drop_fraction"] > 0.3      # a real release, not one broken element
    assert f["count"] >= 10
    assert f["largest_mass_fraction"] < 0.95
    assert f["mass_sum"] == pytest.approx(float(ds["mass"].values.sum()), rel=1e-12)
    assert f["mass_sum"] == pytest.approx(s["specimen"]["mass"], rel=1e-12)
    # before the peak the specimen is one piece
    assert pcff.fragment_statistics(ds, s["peak"]["index"] - 4)["count"] == 1


def test_energy_balance_within_one_percent(crushing_run):
    """Over the burst (elastic maximum to 5 D/c_L after t90) and over the whole run."""
    ds, s = crushing_run
    assert abs(s["energy"]["balance_error"]) < 0.01
    assert abs(s["run_balance_error"]) < 0.01
    e = s["energy"]["end"]
    assert e["fracture"] > 0 and e["kinetic"] > 0 and e["friction"] > 0


def test_splitting_precedes_crushing(splitting_run):
    """With sigma_t << sigma_c the first breaks are tension breaks of the links perpendicular
    to the load (the lateral Poisson tension: axial-splitting cracks), and the peak comes below
    the crushing stress."""
    _, s = splitting_run
    seq = s["sequence"]
    assert seq["first_mode"] == "tension"
    first = seq["events"][: min(5, len(seq["events"]))]
    assert all(mode == "tension" and cos < 0.1 for _, mode, _, cos in first)
    assert s["peak"]["stress"] < 0.85 * s["sigma_c"]
    assert abs(s["run_balance_error"]) < 0.01


def test_theory_sizes_match_physics_table():
    """physics.md §5.4 table (E 370 GPa, rho 3900, K_IC 4 MPa m^0.5, sigma_t 300 MPa,
    Gamma = K^2/E = 43 J/m^2) to its 3 digits, and the limits of Glenn-Chudnovsky."""
    kw = dict(youngs_modulus=370e9, poisson_ratio=0.0, density=3900.0,
              tensile_strength=300e6, k_ic=4e6)
    table = {1e2: (29.9, 0.356, 0.74), 1e4: (1.39, 0.350, 0.30), 1e6: (0.064, 0.060, 0.022)}
    for rate, (g, gc, z) in table.items():
        th = pcff.theory_sizes(rate, **kw)
        assert th["grady"] * 1e3 == pytest.approx(g, rel=0.01)
        assert th["glenn_chudnovsky"] * 1e3 == pytest.approx(gc, rel=0.01)
        assert th["zmr"] * 1e3 == pytest.approx(z, rel=0.03)
    # GC -> 2 K^2 / sigma^2 at low rate and -> Grady at high rate
    assert pcff.glenn_chudnovsky_size(300e6, 370e9, 3900.0, 4e6, 1.0) == \
        pytest.approx(2 * 4e6 ** 2 / 300e6 ** 2, rel=1e-3)
    gamma = 4e6 ** 2 / 370e9
    assert pcff.glenn_chudnovsky_size(300e6, 370e9, 3900.0, 4e6, 1e9) == \
        pytest.approx(pcff.grady_size(gamma, 3900.0, 1e9), rel=0.02)
    assert pcff.fracture_energy(4e6, 370e9, 0.22) == pytest.approx(41.15, rel=1e-3)
    assert math.isclose(pcff.zmr_size(300e6, 370e9, 3900.0, gamma, 1e-6),
                        4.5 * 370e9 * gamma / 300e6 ** 2, rel_tol=1e-3)


def test_burst_observables_are_consistent(crushing_run):
    ds, s = crushing_run
    b = s["burst"]
    t = ds["time"].values
    assert s["peak"]["time"] <= b["t10"] < b["t90"] <= b["t_end"] <= t[-1]
    assert 0.5 < b["duration_D_over_cL"] < 50.0
    assert b["rate"] > 0
    curve = pcff.stress_strain(ds)
    i = s["peak"]["index"]
    # the nominal modulus before the peak is the plane-strain modulus E/(1-nu^2) of the
    # section, less the compliance of the wall spring and the end rows (within 15 %)
    sel = (curve["stress"] > 0.2 * curve["stress"][i]) & (np.arange(t.size) < i)
    slope = np.polyfit(curve["strain"][sel], curve["stress"][sel], 1)[0]
    assert slope == pytest.approx(370e9 / (1 - 0.22 ** 2), rel=0.15)


def test_plot_writes_the_fragmentation_figure(crushing_path, tmp_path):
    """``impactdem plot`` picks the fragmentation figure for a compression run with breaks."""
    from impactdem.plot import _is_pcff, plot_run

    with xr.open_dataset(crushing_path) as ds:
        assert _is_pcff(ds)
    out = plot_run(crushing_path, tmp_path / "pcff.png")
    assert out.stat().st_size > 10_000


@pytest.fixture(scope="module")
def axisymmetric_burst(tmp_path_factory):
    """The study's strengths on the axisymmetric cylinder with the stress-based law (the only
    one with smeared hoop cracking: the meridian cracks of axial splitting)."""
    path = tmp_path_factory.mktemp("pcff") / "axisym_mls.nc"
    run_to_file(pcff_scene(PCFFConfig(space="axisymmetric", link_law="mls-stress", **COARSE)),
                path)
    ds = xr.open_dataset(path)
    yield ds, pcff.summary(ds)
    ds.close()


def test_axisymmetric_cylinder_bursts_with_hoop_cracking(axisymmetric_burst):
    """Until rings had self-contact at the axis, this run stopped with non-finite positions
    1.2 us after the first break: a free ring (no links, no stress) crossed r = 0. Now it runs
    through the burst: no ring centre comes closer to the axis than half R (the self-contact
    holds it at min(R, r0), the axis column at sqrt(3)/2 R; measured 0.85 R), the stored energy
    is released (measured 99.6 %), rings crack along meridians (hoop crack strain > 0), the
    cylinder is in pieces and the balance closes within 1 % (measured -0.27 %; -0.37 % before
    crushed elements' pairs started touching instead of overlapped, validation §11.12). Since
    then crushing books a positive fracture energy (measured +0.91 J; it was negative at finer
    R when the pairs entered contact overlapped), which this test also holds."""
    ds, s = axisymmetric_burst
    R = COARSE["section_radius"]
    assert float(ds["position"].values[:, :, 0].min()) > 0.5 * R
    assert s["burst"]["drop_fraction"] > 0.9
    assert float(ds["hoop_crack"].isel(time=-1).max()) > 0.0
    assert s["fragments"]["count"] >= 10
    assert abs(s["run_balance_error"]) < 0.01
    assert abs(s["energy"]["balance_error"]) < 0.01
    assert s["peak"]["ke_over_elastic_intact"] < 1e-3


@pytest.mark.parametrize("fixture", ["splitting_run", "axisymmetric_burst"])
def test_platen_force_equals_the_boundary_power_over_speed(fixture, request):
    """Two independent readings of the platen load while the platen runs at full speed and
    nothing has broken: the sum of the driven face's element forces (the nominal stress of the
    study) and the boundary power dW/dt over the platen speed. In axisymmetry the face is two
    half-rows R apart (the column ends); the top half-row alone read a third of the load.
    Agreement within 1 % (measured < 0.03 %; the boundary work is sampled per frame, and its
    central difference carries the frame-to-frame oscillation of the force)."""
    ds, s = request.getfixturevalue(fixture)
    c = pcff.stress_strain(ds)
    c_power = pcff.stress_strain(ds.drop_vars("force"))
    v = np.abs(ds["velocity"].values[:, pcff._driven(ds, pcff.specimen(ds)["axis"]),
                                     pcff.specimen(ds)["axis"]]).mean(axis=1)
    bt = np.asarray(ds["break_time"].values, dtype=float)
    first = np.nanmin(bt) if np.isfinite(bt).any() else np.inf
    # the power's central difference reaches one frame ahead: that frame must be intact too
    ahead = np.r_[c["time"][1:], np.inf]
    sel = (v > 0.999 * v.max()) & (ahead < first) & (c["stress"] > 0.3 * s["peak"]["stress"])
    assert sel.sum() >= 10
    ratio = c["stress"][sel] / c_power["stress"][sel]
    assert np.all(np.abs(ratio - 1.0) < 0.01), (ratio.min(), ratio.max())
