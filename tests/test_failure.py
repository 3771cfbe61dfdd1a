"""Failure: the engine part (contracts, masked link loops, events between chunks, operator rebuild,
fracture energy) and the max-stress criterion in uniaxial tension."""

import attrs
import numpy as np
import pytest

from impactdem.analysis import scenes
from impactdem.interfaces import Model
from impactdem.models.strain.least_squares import least_squares_operator
from impactdem.registry import Registry

SIGMA_T = 100e6  # Pa
E, RHO, NU = 200e9, 8000.0, 0.2
W = 2e-3  # m
H = 4 * W


def tension(law: str, space: str = "plane-strain", across: int = 6, **failure) -> dict:
    """Bar pulled quasi-statically (ramp over 16, hold to 80 axial wave transits) to twice the
    failure strain: bottom face fixed axially, top face driven axially, sides free."""
    c0 = (E / RHO) ** 0.5
    T = 80 * H / c0
    v = 2 * SIGMA_T / E * H / T
    ax = "z" if space == "axisymmetric" else "y"
    body = {"shape": "cylinder", "radius": W, "length": H} if space == "axisymmetric" else \
        {"shape": "rectangle", "width": W, "height": H}
    data = {"name": "tension", "body": body, "lattice": {"elements_across": across},
            "material": {"model": "elastic", "density": RHO, "youngs_modulus": E,
                         "poisson_ratio": NU},
            "link_law": {"model": law},
            "failure": {"model": "max-stress", "tensile_strength": SIGMA_T,
                        "compressive_strength": 10 * SIGMA_T, **failure},
            "boundary": [{"model": "fixed", "face": "bottom", "components": [ax]},
                         {"model": "velocity", "face": "top", "velocity": [0.0, v],
                          "components": [ax], "ramp_time": 0.2 * T}],
            "time": {"end": T}, "output": {"frames": 20}}
    if space == "axisymmetric" and law != "mls-stress":
        data["strain_recovery"] = {"model": "least-squares"}
    return data


def with_affine_grips(data: dict, sign: float = 1.0) -> dict:
    """Replace the held and driven faces of ``tension`` (or the compression bar) by affine grips
    at the same nominal strain rate (sign -1: compression)."""
    drive = data["boundary"][1]
    ax = drive["components"][0]
    rate = sign * abs(drive["velocity"][1]) / H
    data["boundary"] = [{"model": "affine-grip", "faces": ["bottom", "top"],
                         "strain_rate": [0.0, rate], "components": [ax],
                         "ramp_time": drive["ramp_time"]}]
    return data


def first_break(data: dict, strength: float, steps: int = 20) -> tuple[float, np.ndarray]:
    """Load until the first break: (|nominal stress| at its peak before it / strength, heights /
    H of the first broken links). Nominal = axial force on the top face over V / L (L the
    lattice's own length, so V / L is its mean cross-section)."""
    sim = scenes.make(data)
    a, lat = sim.arrays, sim.lattice
    top = lat.faces["top"]
    thickness = 1.0 if lat.axisymmetric else lat.thickness
    z, off = a["X"][:, 1], lat.surface_offset
    area = a["volume"].sum() / float(np.max(z + off) - np.min(z - off)) / thickness
    sim.compute_forces()
    nominal = [0.0]
    while not (a["intact"] == 0).any():
        sim.advance(steps, 0.5 * sim.dt_crit)
        nominal.append(abs(float(np.sum(a["f"][top, 1]))) / area)
        assert sim.time < 2e-4, "no break before the end of the loading"
    broken = np.flatnonzero(a["intact"] == 0)
    zb = 0.5 * (a["X"][lat.links[broken, 0], 1] + a["X"][lat.links[broken, 1], 1])
    return max(nominal[:-1]) / strength, zb / H


def notched_bar(model: str, across: int, fracture_energy: float = 100.0, safety: float = 0.5,
                specimen: str = "single") -> dict:
    """Plane-strain bar of elastic links with a notch, pulled to failure: ``double`` is H tall
    with two V-notches 20 % of the width deep at mid-height; ``single`` is H/4 tall with one
    V-notch 30 % deep, so that its elastic energy at the peak is below G_c x ligament and the
    crack grows stably. Both are pulled along y, so their crack runs normal to a link family.
    ``single-x`` is a W x W bar pulled along x with a 90-degree V-notch 30 % deep from the
    bottom face at mid-width (wide enough for the lattice to resolve its tip within R): its
    crack runs along a link family; ``single-y`` is the same bar turned to be pulled along y
    (notch from the left face). The top (right) face moves at a constant speed after a ramp,
    reaching twice the failure strain at T = 80 wave transits, until 1.5 T (max-stress) or 3 T
    (cohesive; ``_end``) (docs/validation.md §9.2)."""
    if specimen in ("single-x", "single-y"):
        return _notched_bar_x(model, across, fracture_energy, safety, specimen == "single-y")
    if specimen == "double":
        h, dn, hw = H, 0.2 * W, 0.05 * W
        verts = [[0, 0], [W, 0], [W, h / 2 - hw], [W - dn, h / 2], [W, h / 2 + hw], [W, h],
                 [0, h], [0, h / 2 + hw], [dn, h / 2], [0, h / 2 - hw]]
    else:
        h, dn, hw = 0.25 * H, 0.3 * W, 0.05 * W
        verts = [[0, 0], [W, 0], [W, h], [0, h], [0, h / 2 + hw], [dn, h / 2], [0, h / 2 - hw]]
    T = 80 * h / (E / RHO) ** 0.5
    failure = {"model": model, "tensile_strength": SIGMA_T, "compressive_strength": 10 * SIGMA_T}
    if model == "cohesive":
        failure["fracture_energy"] = fracture_energy
    return {"name": "notched", "body": {"shape": "polygon", "vertices": verts},
            "lattice": {"elements_across": across},
            "material": {"model": "elastic", "density": RHO, "youngs_modulus": E,
                         "poisson_ratio": NU},
            "link_law": {"model": "elastic"}, "failure": failure,
            "boundary": [{"model": "fixed", "face": "bottom", "components": ["y"]},
                         {"model": "velocity", "face": "top",
                          "velocity": [0.0, 2 * SIGMA_T / E * h / T], "components": ["y"],
                          "ramp_time": 0.2 * T}],
            "time": {"end": _end(model) * T, "safety_factor": safety}, "output": {"frames": 30}}


def _end(model: str) -> float:
    """Run length of ``notched_bar`` in loading times T: a brittle bar has separated by 1.5 T
    (after that its free halves ring and break links far from the crack: max-stress on
    single-x, K = 12, 0.21 G_c A at 1.5 T, 0.43 at 3 T); a cohesive crack needs the opening of
    its longest-softening links, up to 3 T with the ``crack`` onset."""
    return 3.0 if model == "cohesive" else 1.5


def _notched_bar_x(model: str, across: int, fracture_energy: float, safety: float,
                   along_y: bool = False) -> dict:
    dn = 0.3 * W  # notch depth = half-width at the mouth: a 90-degree V
    verts = [[0, 0], [W / 2 - dn, 0], [W / 2, dn], [W / 2 + dn, 0], [W, 0], [W, W], [0, W]]
    if along_y:  # the notch from the left face at mid-height, pulled along y
        verts = [[y, x] for x, y in reversed(verts)]
    T = 80 * W / (E / RHO) ** 0.5
    failure = {"model": model, "tensile_strength": SIGMA_T, "compressive_strength": 10 * SIGMA_T}
    if model == "cohesive":
        failure["fracture_energy"] = fracture_energy
    v = 2 * SIGMA_T / E * W / T
    return {"name": "notched-x", "body": {"shape": "polygon", "vertices": verts},
            "lattice": {"elements_across": across},
            "material": {"model": "elastic", "density": RHO, "youngs_modulus": E,
                         "poisson_ratio": NU},
            "link_law": {"model": "elastic"}, "failure": failure,
            "boundary": [{"model": "fixed", "face": "bottom" if along_y else "left",
                          "components": ["y" if along_y else "x"]},
                         {"model": "velocity", "face": "top" if along_y else "right",
                          "velocity": [0.0, v] if along_y else [v, 0.0],
                          "components": ["y" if along_y else "x"], "ramp_time": 0.2 * T}],
            "time": {"end": _end(model) * T, "safety_factor": safety}, "output": {"frames": 30}}


def notch_ligament(specimen: str) -> float:
    """Ligament width [m] of ``notched_bar``."""
    return W - (2 * 0.2 * W if specimen == "double" else 0.3 * W)


def test_contracts_are_checked_at_registration():
    """A class that lacks a member of its kind's contract is refused, naming what is missing."""

    @attrs.frozen
    class NoModes(Model):
        kind = "failure"
        name = "no-modes"

    @attrs.frozen
    class NoRange:
        kind = "link_law"
        name = "no-range"

        def setup(self, ctx):
            return None

        def validate(self, scene):
            return None

    reg = Registry()
    with pytest.raises(ValueError, match="failure contract: missing 'modes'"):
        reg.add(NoModes)
    with pytest.raises(ValueError, match="missing 'stable_nu'"):
        reg.add(NoRange)
    with pytest.raises(ValueError, match="attrs class"):
        reg.add(type("Plain", (Model,), {"kind": "boundary", "name": "plain"}))


def test_failure_code_only_where_a_scene_uses_failure():
    """No failure model: no mask, no failure pass, no per-link force record in the step."""
    plain = scenes.make({k: v for k, v in tension("elastic").items() if k != "failure"})
    src = plain.module.SOURCE_PATH.read_text()
    assert "intact" not in src and "link_f" not in src and "nb = failure" not in src
    broken = scenes.make(tension("elastic"))
    src = broken.module.SOURCE_PATH.read_text()
    assert "if intact[l] == 0:" in src and "nb = failure(" in src
    assert set(broken.link_outputs) == {"break_time", "break_mode"}


def test_uniaxial_tension_breaks_at_sigma_t_and_closes_the_energy_balance():
    """Elastic links, plane strain. The virial stress across a link along the load is the
    continuum stress (exact to 1e-4 in an affine state), so the bar breaks when the axial stress
    reaches sigma_t; the fixed and driven faces concentrate stress by a few per cent (zig-zag
    face rows held flat), so the first break comes at 0.93-0.97 sigma_t nominal, next to a face
    (band [0.9, 1.0]). Breaking releases the stored energy of the links: the fracture bucket is
    positive and the balance closes within 1 %."""
    sim = scenes.make(tension("elastic"))
    a = sim.arrays
    top = sim.lattice.faces["top"]
    edge = np.sqrt(3.0) / 2 * sim.lattice.section_radius
    area = a["X"][:, 0].max() - a["X"][:, 0].min() + 2 * edge
    sim.compute_forces()
    steps = 20
    nominal = []
    while not (a["intact"] == 0).any():
        sim.advance(steps, 0.5 * sim.dt_crit)
        nominal.append(-float(np.sum(a["f"][top, 1])) / area)
        assert sim.time < 1e-4, "no break before twice the failure strain"
    peak = max(nominal[:-1]) / SIGMA_T
    assert 0.90 < peak < 1.0
    assert set(np.unique(a["break_mode"][a["intact"] == 0])) == {1}
    assert np.all(np.isfinite(a["break_time"][a["intact"] == 0]))
    assert np.all(np.isnan(a["break_time"][a["intact"] == 1]))

    sim2 = scenes.make(tension("elastic"))
    summary = sim2.run()
    assert summary["energy"]["fracture"] > 0.1 * summary["energy"]["boundary_work"]
    assert abs(summary["energy_balance_error"]) < 0.01


@pytest.mark.parametrize("law", ["elastic", "mls-stress"])
def test_tension_with_affine_grips_breaks_at_sigma_t_within_2_percent(law):
    """With both end faces on affine grips (every face element moves as the uniform strain
    field would) the bar is uniform up to its ends, and the first break comes at the nominal
    sigma_t within 2 % at K = 12 (measured 0.990 elastic, 0.982 mls-stress; docs/validation.md
    §9.1). What is left is the lattice's free side columns, which carry 3-4 % less than the
    interior, a share that falls as 1/K (0.977 / 0.987 at K = 6). The held faces of
    ``tension`` give 0.95 at K = 12."""
    peak, heights = first_break(with_affine_grips(tension(law, across=12)), SIGMA_T)
    assert 0.98 <= peak <= 1.0
    # nothing singles out the ends any more: first breaks are spread along the bar
    assert np.ptp(heights) > 0.5


def test_operator_rebuilt_after_breaks_equals_a_fresh_fit():
    """Axisymmetric elastic bar (least squares, ring weights): after links broke, the operator in
    the run equals a fresh least-squares fit over the intact links, except that elements with
    fewer than the law's intact links (6 in axisymmetry) have no fit (flag 2, zero weights) and
    are marked free; damage is the broken fraction of each element's links."""
    sim = scenes.make(tension("elastic", "axisymmetric"))
    sim.run()
    a, lat = sim.arrays, sim.lattice
    intact = a["intact"].astype(bool)
    assert (~intact).sum() > 0
    r = lat.positions[:, 0]
    w = 0.5 * (r[lat.links[:, 0]] + r[lat.links[:, 1]])
    ptr, idx, grad, flag = least_squares_operator(lat.positions, lat.links, w, intact=intact)
    np.testing.assert_array_equal(ptr, a["strain.ptr"])
    np.testing.assert_array_equal(idx, a["strain.idx"])
    count = np.bincount(lat.links[intact].ravel(), minlength=lat.n_elements)
    free = count < 6
    np.testing.assert_array_equal(a["free"].astype(bool), free | (flag == 2))
    owner = np.repeat(np.arange(lat.n_elements), np.diff(ptr))
    keep = ~free[owner]
    np.testing.assert_allclose(a["strain.grad"][keep], grad[keep], rtol=0, atol=1e-12)
    assert np.all(a["strain.grad"][~keep] == 0.0)
    total = np.bincount(lat.links.ravel(), minlength=lat.n_elements)
    np.testing.assert_allclose(a["damage"], 1.0 - count / total)


def test_bad_failure_parameters_name_the_key():
    from impactdem.errors import SceneError

    with pytest.raises(SceneError, match="failure.tensile_strength"):
        scenes.make(tension("elastic", tensile_strength=-1.0))
    with pytest.raises(SceneError, match="failure.compressive_strength"):
        scenes.make(tension("elastic", compressive_strength=1e6))


def test_smeared_hoop_cracking_of_an_expanding_cylinder():
    """Mode H, axisymmetric alumina-like disc expanding radially at 20 m/s at the rim (hoop
    stress rho c v ~ 0.8 GPa > sigma_t = 300 MPa, links made unbreakable): every ring cracks
    along its meridians, the hoop stress then stays at or below sigma_t (up to the one-step
    overshoot at the onset), the cracks release energy and the balance closes within 1 % at the
    default step (measured 0.32 %; the onset is a topology event between steps, booked at fixed
    positions: docs/validation.md §9.3; it was first order in dt, 3.6 % here, when the onset
    happened inside the force evaluation)."""
    st = 300e6
    data = {"name": "ring", "body": {"shape": "cylinder", "radius": 2e-3, "length": 1e-3},
            "lattice": {"elements_across": 8},
            "material": {"model": "elastic", "density": 3900.0, "youngs_modulus": 370e9,
                         "poisson_ratio": 0.22},
            "link_law": {"model": "mls-stress"},
            "failure": {"model": "max-stress", "tensile_strength": st,
                        "compressive_strength": 10 * st},
            "time": {"end": 2e-6}, "output": {"frames": 20}}
    sim = scenes.make(data)
    a = sim.arrays
    a["failure.strength"][:] = 1e20
    a["v"][:, 0] = 20.0 * a["X"][:, 0] / 2e-3
    summary = sim.run()
    assert np.isfinite(a["hoop_time"]).all()
    assert (a["hoop_crack"] > 0).any()
    assert a["sigma"][:, 3].max() <= 1.05 * st
    assert summary["energy"]["fracture"] > 0
    assert abs(summary["energy_balance_error"]) < 0.01


def test_cohesive_link_dissipates_its_fracture_energy():
    """A chain of 20 elements (one column: vertical links only) pulled to three times the
    failure strain, one link weaker (sigma_t) than the others (2 sigma_t): only that link
    softens and breaks, and the work of separation it dissipates is G_c a_l (a_l its
    crack-area share) within 5 %. The error is first order in the step (+12 % at the default
    safety factor 0.5, +2.5 % at 0.1, +0.5 % at 0.02, measured), so the test runs at 0.1; the
    balance, which books the softening and corrects the step's forces, closes within 1 %."""
    R, Gc, st = 1e-4, 50.0, SIGMA_T
    height = 40 * R
    T = 200 * height / (E / RHO) ** 0.5
    data = {"name": "chain",
            "body": {"shape": "rectangle", "width": np.sqrt(3) * R, "height": height},
            "lattice": {"section_radius": R},
            "material": {"model": "elastic", "density": RHO, "youngs_modulus": E,
                         "poisson_ratio": NU},
            "link_law": {"model": "elastic"},
            "failure": {"model": "cohesive", "tensile_strength": st,
                        "compressive_strength": 10 * st, "fracture_energy": Gc},
            "boundary": [{"model": "fixed", "face": "bottom"},
                         {"model": "velocity", "face": "top",
                          "velocity": [0.0, 3 * st / E * height / T], "ramp_time": 0.1 * T}],
            "time": {"end": T, "safety_factor": 0.1}, "output": {"frames": 20}}
    sim = scenes.make(data)
    a = sim.arrays
    weak = a["links"].shape[0] // 2
    a["failure.strength"][:] = 2 * st
    a["failure.strength"][weak] = st
    summary = sim.run()
    assert np.flatnonzero(a["intact"] == 0).tolist() == [weak]
    assert np.flatnonzero(a["link_scale"] < 1).tolist() == [weak]
    share = a["failure.onset"][weak, 3]
    # isotropic share of a link along the load (e1): (2/sqrt(3)) R w = (2/3) A_l
    from impactdem.models.failure.max_stress import link_area
    assert share == pytest.approx(2.0 / 3.0 * link_area(sim.lattice)[weak], rel=1e-9)
    assert summary["energy"]["fracture"] == pytest.approx(Gc * share, rel=0.05)
    assert abs(summary["energy_balance_error"]) < 0.01


def test_cohesive_links_that_break_dissipate_their_share_with_shear_springs():
    """Single-notch bar, K = 6, nu = 0.2 (tangential springs carry load): the links that break
    dissipate G_c times their crack-area shares within 5 % (measured +0.4 %, +2.8 % with the
    normal onset; softening on the normal stretch alone gave +40 % to +70 %, the tangential
    springs' energy on top), and the balance closes within 1 %."""
    sim = scenes.make(notched_bar("cohesive", 6))
    summary = sim.run()
    a = sim.arrays
    broken = a["intact"] == 0
    assert broken.sum() >= 5, "the notch did not crack through"
    onset = a["failure.onset"]
    assert onset[broken, 4].sum() == pytest.approx(100.0 * onset[broken, 3].sum(), rel=0.05)
    assert onset[:, 4].sum() == pytest.approx(summary["energy"]["fracture"], rel=1e-6)
    assert abs(summary["energy_balance_error"]) < 0.01


def test_cohesive_refuses_the_stress_based_law():
    from impactdem.errors import ModelError

    data = tension("mls-stress")
    data["failure"] = {"model": "cohesive", "tensile_strength": SIGMA_T,
                       "compressive_strength": 10 * SIGMA_T, "fracture_energy": 40.0}
    with pytest.raises(ModelError, match="softens the links"):
        scenes.make(data)
