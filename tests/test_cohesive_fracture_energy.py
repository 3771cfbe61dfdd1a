"""Issue 7, check 1 with ``cohesive``: the fracture energy of a notched bar is G_c x crack area
within 5 % at three resolutions, where brittle ``max-stress`` dissipates an amount that depends
on the element size (docs/validation.md §9.2).

Specimens ``single-x`` and ``single-y`` of ``test_failure.notched_bar``: plane strain, elastic
links, nu 0.2, sigma_t 100 MPa, G_c 100 J/m^2 (Hillerborg length E G_c / sigma_t^2 = 2 mm),
2 x 2 mm, a 90-degree V-notch 30 % deep, ligament A = 1.4 mm x 1 m, stored energy at the peak
below G_c A (the crack grows stably). Pulled along x the crack runs along a link family, along
y normal to one. "Crack area" is measured two ways: the projected ligament A, and the crack
surface the lattice made, sum(a_l) over the broken links.
"""

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from impactdem.analysis import scenes
from impactdem.models.failure.max_stress import link_area
from test_failure import notch_ligament, notched_bar

GC = 100.0  # J/m^2


def pull(model: str, across: int, specimen: str = "single-x", tension: str | None = None) -> dict:
    """Run a notched bar to the end: fracture energy over G_c A (projected ligament) and over
    G_c sum(a_l) (the crack area the broken links made), that area over A, the energy of the
    links that softened without breaking over G_c A (and its part in links along y), the
    fragment count, the energy balance error."""
    data = notched_bar(model, across, GC, specimen=specimen)
    if tension is not None:
        data["failure"]["tension"] = tension
    sim = scenes.make(data)
    summary = sim.run()
    a = sim.arrays
    lig = notch_ligament(specimen)
    broken = a["intact"] == 0
    links = a["links"][~broken]
    n = a["x"].shape[0]
    graph = coo_matrix((np.ones(len(links)), (links[:, 0], links[:, 1])), shape=(n, n))
    out = {"fracture": summary["energy"]["fracture"] / (GC * lig),
           "fragments": connected_components(graph, directed=False)[0],
           "balance": summary["energy_balance_error"]}
    if model == "cohesive":
        onset = a["failure.onset"]
        soft = (a["link_scale"] < 1) & ~broken
        share = onset[broken, 3].sum()
        d = a["X"][a["links"][:, 1]] - a["X"][a["links"][:, 0]]
        along_y = np.abs(d[:, 0]) < 1e-9 * np.abs(d).max()
        out.update(per_crack=summary["energy"]["fracture"] / (GC * share), area=share / lig,
                   diffuse=onset[soft, 4].sum() / (GC * lig),
                   diffuse_along_y=onset[soft & along_y, 4].sum() / (GC * lig),
                   shares=onset[broken, 3], link_area=link_area(sim.lattice)[broken],
                   R=sim.lattice.section_radius)
    return out


def check_cohesive(r: dict, ligament: bool = True) -> None:
    """The check: one crack that separates the bar and dissipates G_c per unit of its area.
    5 % is the issue's band; measured (validation §9.2, default onset) 1.000-1.025 against the
    crack area at K = 9-24, the rest being the per-link dynamic overshoot (first order in the
    step). Against the ligament when ``ligament``: the crack area converges to A as the lattice
    resolves the notch tip and the path (single-x 0.97-1.02 A at K >= 9, single-y 1.06 / 1.03 /
    1.01 / 1.00 at K = 9 / 12 / 18 / 24)."""
    assert r["fragments"] == 2, "the bar did not separate"
    assert r["per_crack"] == pytest.approx(1.0, abs=0.05)
    # one crack, not two (the K = 6 single-x bar cracks twice: 1.95 A)
    assert 0.95 < r["area"] < 1.10
    if ligament:
        assert r["fracture"] == pytest.approx(1.0, abs=0.05)
    # no diffuse zone: measured 0.002-0.026 G_c A (with the normal onset along y: 0.5-0.8)
    assert r["diffuse"] < 0.04
    assert abs(r["balance"]) < 0.01


@pytest.mark.parametrize("specimen", ["single-x", "single-y"])
def test_cohesive_fracture_energy_is_gc_times_crack_area(specimen):
    """K = 9 and 12, default onset (``crack``): the total fracture energy is G_c x the crack
    area within 5 % for a crack along a link family and for one normal to it (measured
    1.024 / 1.005 and 1.019 / 1.025), against the ligament too along x (1.042 / 0.975)."""
    for k in (9, 12):
        check_cohesive(pull("cohesive", k, specimen), ligament=specimen == "single-x")


def test_normal_onset_along_a_link_family_down_to_k6():
    """With the normal-stress onset the crack along a link family (single-x) meets the band
    against both measures already at K = 6 (measured 0.991 / 1.018; 0.981 / 1.010 at K = 12),
    where the default onset cracks the coarse bar twice."""
    for k in (6, 12):
        check_cohesive(pull("cohesive", k, "single-x", tension="normal"))


def test_normal_onset_is_bridged_across_a_link_family():
    """Why the default onset is ``crack``: pulled along y, the crack must cut the links at 60
    degrees to the load, whose normal stress is about sigma_yy / 4; with the normal onset they
    start only after the links along the load have softened and bridge the crack meanwhile, and
    rows of links along the load beside the crack soften too. Measured at K = 12: 0.81 G_c A
    softened without breaking, 94 % of it in links along the load, total 1.6 G_c x crack area;
    with the crack onset 0.026 G_c A and 1.025."""
    normal = pull("cohesive", 12, "single-y", tension="normal")
    assert normal["diffuse"] > 0.4
    assert normal["diffuse_along_y"] > 0.9 * normal["diffuse"]
    assert normal["per_crack"] > 1.3
    crack = pull("cohesive", 12, "single-y")
    assert crack["diffuse"] < 0.1 * normal["diffuse"]


def test_brittle_dissipation_depends_on_element_size():
    """max-stress on the same bars: the energy released is the stored energy of the links that
    break, which shrinks with the element size; measured single-x 0.277 -> 0.212, single-y
    0.532 -> 0.455 G_c A from K = 6 to 12 (not monotone at every K: 0.416 / 0.651 at K = 9,
    where the coarse crack path breaks more links). Both separate at K = 12; at K = 6 the
    single-y crack arrests (one fragment at the end, 14 links broken)."""
    for specimen in ("single-x", "single-y"):
        coarse, fine = (pull("max-stress", k, specimen) for k in (6, 12))
        assert fine["fragments"] == 2
        assert fine["fracture"] < coarse["fracture"] < 0.6


def test_isotropic_crack_share_of_links_along_a_crack_along_a_link_family():
    """The crack of ``single-x`` runs along the lattice's axis-1 link family and cuts the links
    at 30 degrees to the load, one per R of crack: the isotropic share gives each of them
    (2/sqrt(3)) R w |n.e1| = R w (e1 the load direction), against (sqrt(3)/2) R w for the
    uniform share, which leaves such a crack 13 % short (0.85 G_c A measured). At the notch tip
    e1 turns towards the link (measured up to +7 % on the first links, within 1.6 % on the
    others), never beyond the formula's bound (2/sqrt(3)) R w for a link along e1."""
    r = pull("cohesive", 12)
    w = r["link_area"] / (np.sqrt(3.0) * r["R"])  # the out-of-plane measure of each broken link
    ratio = r["shares"] / (r["R"] * w)
    assert np.median(ratio) == pytest.approx(1.0, abs=0.01)
    assert np.all(ratio > 0.98) and np.all(ratio <= 2.0 / np.sqrt(3.0) + 1e-12)


@pytest.mark.slow
def test_cohesive_fracture_energy_table_at_three_resolutions():
    """The validation table, K = 12, 18, 24, default onset: within the 5 % band against the
    crack area for both crack directions, against the ligament along x at every K and along y
    from K = 18 (1.020, 0.997); max-stress at K = 24 dissipates under 0.7 x its K = 6 value
    (0.172 / 0.277 single-x, 0.214 / 0.532 single-y)."""
    for specimen in ("single-x", "single-y"):
        for k in (12, 18, 24):
            check_cohesive(pull("cohesive", k, specimen),
                           ligament=specimen == "single-x" or k >= 18)
        brittle = [pull("max-stress", k, specimen)["fracture"] for k in (6, 24)]
        assert brittle[1] < 0.7 * brittle[0]


def test_the_example_is_the_validated_bar():
    """examples/cohesive_fracture_energy.toml is ``single-x`` at K = 12: same lattice, and its
    fracture energy is the table's 0.975 G_c A (to 1e-6: the same scene)."""
    from pathlib import Path

    from impactdem.config import load_scene
    from impactdem.engine import Simulation

    path = Path(__file__).resolve().parents[1] / "examples" / "cohesive_fracture_energy.toml"
    sim = Simulation(load_scene(path))
    ref = scenes.make(notched_bar("cohesive", 12, GC, specimen="single-x"))
    np.testing.assert_allclose(sim.arrays["X"], ref.arrays["X"], rtol=0, atol=1e-15)
    summary = sim.run()
    fracture = summary["energy"]["fracture"] / (GC * notch_ligament("single-x"))
    assert fracture == pytest.approx(pull("cohesive", 12)["fracture"], rel=1e-6)
    assert abs(summary["energy_balance_error"]) < 0.01
