"""The 3D alumina PCFF cylinder, very coarse (issue 13; docs/validation.md §13.15): a whole
cylinder-3d D 5 mm, H 10 mm at R = 0.5 mm (FCC, paper-3d links, max-stress, coulomb mu 0.3,
analysis/pcff3d.py), run once per module."""

import numpy as np
import pytest
import xarray as xr

from impactdem.analysis import pcff, pcff3d
from impactdem.analysis.pcff_scene import run_to_file

R = 0.5e-3  # m


@pytest.fixture(scope="module")
def crushing_run(tmp_path_factory):
    """sigma_t = sigma_c, no scatter (m = 0): the first failure is the element criterion at
    sigma_c, the analytic peak of a uniform uniaxial state."""
    cfg = pcff3d.PCFF3DConfig(section_radius=R, tensile_strength=2.5e9, weibull_modulus=0.0)
    path = tmp_path_factory.mktemp("pcff3d") / "crush.nc"
    run_to_file(pcff3d.pcff3d_scene(cfg), path)
    ds = xr.open_dataset(path)
    ds.load()
    return ds, pcff3d.summary(ds)


def test_peak_within_band_of_sigma_c(crushing_run):
    """The element criterion fires at sigma_c in a uniform uniaxial state, so the analytic peak
    is sigma_c. The coarse whole cylinder peaks below it: its partly filled cells at the curved
    surface are softer than the bulk and carry less, so an interior element (a full cell, 12
    links) reaches -sigma_c first (measured 0.70 sigma_c at R 0.5 mm, 0.81 at R 0.3 mm: the
    deficit shrinks with the surface fraction). Band [0.6, 1.0] sigma_c; the first break is
    crushing."""
    _, s = crushing_run
    ratio = s["peak"]["stress"] / s["sigma_c"]
    assert 0.6 <= ratio <= 1.0, ratio
    assert s["sequence"]["first_mode"] == "compression"


def test_quasi_static_before_the_first_break(crushing_run):
    """KE/U < 1e-3 over the loading frames above half the peak before the first break (the
    ramp over 8 axial transits keeps it small; measured 3.7e-4)."""
    _, s = crushing_run
    assert s["peak"]["ke_over_elastic_intact"] < 1e-3


def test_fragments_after_the_peak_and_masses_sum(crushing_run):
    """One body up to the peak; at least 5 fragments at the end (measured 61, the crushed
    elements and one block of 79 % of the mass); the fragment masses sum to the specimen mass
    (to round-off)."""
    ds, s = crushing_run
    f = s["fragments_final"]
    assert pcff3d.fragment_statistics(ds, max(s["peak"]["index"] - 4, 0))["count"] == 1
    assert f["count"] >= 5
    assert f["mass_sum"] == pytest.approx(float(ds["mass"].values.sum()), rel=1e-12)
    assert f["mass_sum"] == pytest.approx(s["specimen"]["mass"], rel=1e-12)


def test_energy_balance_within_one_percent(crushing_run):
    """The run's balance and that of the burst interval within 1 % (measured -1.8e-4 and
    -8e-5); fracture, friction and the contact between the broken pieces (3D coulomb, its
    potential in the report: 0.41 J at the end of the burst) are booked."""
    ds, s = crushing_run
    assert abs(s["run_balance_error"]) < 0.01
    assert abs(s["energy"]["balance_error"]) < 0.01
    e = pcff.scene_of(ds)
    assert e["contact"]["model"] == "coulomb"
    assert float(ds["energy_fracture"].values[-1]) > 0.0
    assert float(ds["energy_friction"].values[-1]) > 0.0
    assert float(ds["energy_contact_potential"].values.max()) > 0.0


def test_volume_equivalent_size_of_the_whole_specimen(crushing_run):
    """At t = 0 there is one fragment whose volume-equivalent diameter is that of the
    cylinder's volume (mass / rho; the lattice's volume is the cylinder's within 5 %)."""
    ds, s = crushing_run
    f = pcff3d.fragment_statistics(ds, 0)
    d = (6.0 * s["specimen"]["volume"] / np.pi) ** (1.0 / 3.0)
    assert f["count"] == 1
    assert f["mean_size"] == pytest.approx(d, rel=0.05 / 3.0)
