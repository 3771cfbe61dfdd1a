"""Issue 7, check 1 with ``cohesive``: the fracture energy of a notched bar is G_c x crack area
within 5 % at three resolutions, where brittle ``max-stress`` dissipates less the finer the
lattice (docs/validation.md §9.2).

Specimen ``single-x`` of ``test_failure.notched_bar``: plane strain, elastic links, nu 0.2,
sigma_t 100 MPa, G_c 100 J/m^2 (Hillerborg length E G_c / sigma_t^2 = 2 mm), 2 x 2 mm pulled
along x, 90-degree V-notch 30 % deep: ligament A = 1.4 mm x 1 m, stored energy at the peak below
G_c A (the crack grows stably). Its crack runs along a link family, so every link it cuts lies
30 degrees off the load and starts softening with its neighbours on the crack line; pulled along
y (crack normal to a link family) the links at 60 degrees bridge the crack and a diffuse zone
softens beside it (1.8 G_c A, validation §9.2): not asserted here, it is the open item.
"""

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from impactdem.analysis import scenes
from impactdem.models.failure.max_stress import link_area
from test_failure import notch_ligament, notched_bar

GC = 100.0  # J/m^2


def pull(model: str, across: int) -> dict:
    """Run ``single-x`` to the end; fracture energy over G_c A (projected ligament) and over
    G_c sum(a_l) (the crack area the broken links made), the energy of the links that softened
    without breaking over G_c A, the fragment count, the energy balance error."""
    sim = scenes.make(notched_bar(model, across, GC, specimen="single-x"))
    summary = sim.run()
    a = sim.arrays
    lig = notch_ligament("single-x")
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
        out.update(per_crack=summary["energy"]["fracture"] / (GC * share),
                   diffuse=onset[soft, 4].sum() / (GC * lig), shares=onset[broken, 3],
                   area=link_area(sim.lattice)[broken], R=sim.lattice.section_radius)
    return out


def check_cohesive(r: dict) -> None:
    # 5 %: the band. Measured (validation §9.2): against the ligament 0.991 / 0.981 /
    # 1.016, against the crack area 1.018 / 1.010 / 1.013 at K = 6 / 12 / 24; the rest is the
    # per-link dynamic overshoot (first order in the step) and the lattice's notch tip (within R)
    assert r["fragments"] == 2, "the bar did not separate"
    assert r["fracture"] == pytest.approx(1.0, abs=0.05)
    assert r["per_crack"] == pytest.approx(1.0, abs=0.05)
    # no diffuse zone: measured 0.004-0.009 G_c A (the y-pulled bar: 0.4-0.65)
    assert r["diffuse"] < 0.02
    assert abs(r["balance"]) < 0.01


def test_cohesive_fracture_energy_is_gc_times_crack_area_at_two_resolutions():
    """K = 6 and 12: the total fracture energy is G_c A within 5 % against both the ligament and
    the crack area the broken links made, with no diffuse zone; brittle max-stress dissipates
    less than half of it, and less at K = 12 than at K = 6 (measured 0.277, 0.212)."""
    brittle = []
    for k in (6, 12):
        check_cohesive(pull("cohesive", k))
        r = pull("max-stress", k)
        assert r["fragments"] == 2
        brittle.append(r["fracture"])
    assert brittle[0] < 0.5
    assert brittle[1] < brittle[0]


def test_isotropic_crack_share_of_links_along_a_crack_along_a_link_family():
    """The crack of ``single-x`` runs along the lattice's axis-1 link family and cuts the links
    at 30 degrees to the load, one per R of crack: the isotropic share gives each of them
    (2/sqrt(3)) R w |n.e1| = R w (e1 the load direction), against (sqrt(3)/2) R w for the
    uniform share, which leaves such a crack 13 % short (0.85 G_c A measured). At the notch tip
    e1 turns towards the link (measured +6.9 % on the first link, within 1.6 % on the others),
    never beyond the formula's bound (2/sqrt(3)) R w for a link along e1."""
    r = pull("cohesive", 12)
    w = r["area"] / (np.sqrt(3.0) * r["R"])  # the out-of-plane measure of each broken link
    ratio = r["shares"] / (r["R"] * w)
    assert np.median(ratio) == pytest.approx(1.0, abs=0.01)
    assert np.all(ratio > 0.98) and np.all(ratio <= 2.0 / np.sqrt(3.0) + 1e-12)


@pytest.mark.slow
def test_cohesive_fracture_energy_table_at_three_resolutions():
    """The validation table: K = 6, 12, 24 within the 5 % band; max-stress falls with the
    element size (0.277, 0.212, 0.172 G_c A measured)."""
    brittle = []
    for k in (6, 12, 24):
        check_cohesive(pull("cohesive", k))
        brittle.append(pull("max-stress", k)["fracture"])
    assert brittle[0] > brittle[1] > brittle[2]


def test_the_example_is_the_validated_bar():
    """examples/cohesive_fracture_energy.toml is ``single-x`` at K = 12: same lattice, and its
    fracture energy is the table's 0.981 G_c A (to 1e-6: the same scene)."""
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
