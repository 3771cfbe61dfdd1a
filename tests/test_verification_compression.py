"""Issue 7, check 2: compressive element failure of the max-stress criterion in uniaxial
compression (plane strain and axisymmetric; the default stress-based law ``mls-stress`` and the
link-force law ``elastic``, whose criterion stress is the virial stress of its links).

What is measured (docs/validation.md §10.1): the criterion fires when the smallest principal
stress of an element reaches -sigma_c (the broken element's stress one check before its break
is within 1 % of sigma_c: the overshoot of 10 steps of loading), every break is mode 2
(compression), and the nominal stress F/A on the driven face at the first break lies at
0.89-0.95 sigma_c, not within 2 %: the first break is always 2-5 rows from a held face, where the
zig-zag end rows, held flat, concentrate the compressive stress by 5-11 % (the mid-height
section carries 0.90-0.96 sigma_c at the same instant, the rest is the dynamic head of the slow
ramp). The tolerance of the nominal check is therefore the band [0.85, 1.0]. Loaded along x
(across the columns, whose faces are flat) in uniaxial strain, every constraint is compatible
with the affine state, and the elastic-link bar fails at 0.998 sigma_c nominal.
"""

import numpy as np
import pytest

from impactdem.analysis import scenes
from test_failure import SIGMA_T, tension

SIGMA_C = SIGMA_T  # Pa: the strengths of test_failure's bar, 100 MPa
E, RHO, NU = 200e9, 8000.0, 0.2
W = 2e-3  # m
H = 4 * W


def compression(law: str, space: str = "plane-strain", across: int = 6) -> dict:
    """Bar shortened quasi-statically (ramp over 16, then constant speed, 80 axial wave
    transits) to twice the failure strain: bottom face held axially, top face driven axially,
    sides free. sigma_t = sigma_c so that only the compressive criterion can fire. The bar of
    ``test_failure.tension`` driven the other way."""
    data = tension(law, space, across, compressive_strength=SIGMA_C)
    data["name"] = "compression"
    drive = data["boundary"][1]
    drive["velocity"] = [0.0, -drive["velocity"][1]]
    return data


def smallest_principal(s: np.ndarray) -> np.ndarray:
    """(n,) smallest principal stress [Pa] of (n, 4) stresses (00, 11, 01, out-of-plane)."""
    mean = 0.5 * (s[:, 0] + s[:, 1])
    rad = np.sqrt(0.25 * (s[:, 0] - s[:, 1]) ** 2 + s[:, 2] ** 2)
    return np.minimum(mean - rad, s[:, 3])


def first_compressive_break(data: dict, steps: int = 10):
    """Load until the first break; return (nominal stress peak / sigma_c, smallest principal
    stress / -sigma_c of the broken elements one check before, mid-height section mean of the
    same, break modes, rows (in R) of the broken elements, number of rows)."""
    sim = scenes.make(data)
    a, lat = sim.arrays, sim.lattice
    key = "sigma" if "sigma" in a else "failure.sigma"
    top = lat.faces["top"]
    thickness = 1.0 if lat.axisymmetric else lat.thickness
    area = a["volume"].sum() / H / thickness  # the cells tile the bar: V / H
    sim.compute_forces()
    nominal, before = [], None
    while not (a["intact"] == 0).any():
        before = a[key].copy()
        sim.advance(steps, 0.5 * sim.dt_crit)
        nominal.append(float(np.sum(a["f"][top, 1])) / area)
        assert sim.time < 1e-4, "no break before twice the failure strain"
    broken = np.flatnonzero(a["intact"] == 0)
    n_links = np.bincount(lat.links.ravel(), minlength=lat.n_elements)
    n_broken = np.bincount(lat.links[broken].ravel(), minlength=lat.n_elements)
    failed = np.flatnonzero(n_broken == n_links)
    smin = smallest_principal(before) / -SIGMA_C
    y = a["X"][:, 1]
    mid = np.abs(y - H / 2) < 2 * lat.section_radius
    rows = np.round(y / lat.section_radius).astype(int)
    return (max(nominal[:-1]) / SIGMA_C, smin[failed], np.average(smin[mid],
            weights=a["volume"][mid]), np.unique(a["break_mode"][broken]), rows[failed],
            rows.max())


def uniaxial_strain_x(law: str, rows: int = 6) -> dict:
    """Plane-strain block 8 mm (x) x 2 mm (y) shortened along x, across the lattice columns:
    the left column held in x, the right column driven in x (ramp over 16, 80 transits to twice
    the failure strain), top and bottom on rollers (y held). Every constraint is compatible with
    the affine uniaxial-strain state: a whole column at one x, and v_y = 0 on both zig-zag rows
    of the top and bottom faces. sigma_t = sigma_c."""
    length, height = 4 * W, W
    R = height / (2 * rows)
    c0 = (E / RHO) ** 0.5
    T = 80 * length / c0
    v = 2 * SIGMA_C / E * length / T
    return {"name": "compression-x", "body": {"shape": "rectangle", "width": length,
                                              "height": height},
            "lattice": {"section_radius": R},
            "material": {"model": "elastic", "density": RHO, "youngs_modulus": E,
                         "poisson_ratio": NU},
            "link_law": {"model": law},
            "failure": {"model": "max-stress", "tensile_strength": SIGMA_C,
                        "compressive_strength": SIGMA_C},
            "boundary": [{"model": "fixed", "face": "left", "components": ["x"]},
                         {"model": "velocity", "face": "right", "velocity": [-v, 0.0],
                          "components": ["x"], "ramp_time": 0.2 * T},
                         {"model": "fixed", "face": "top", "components": ["y"]},
                         {"model": "fixed", "face": "bottom", "components": ["y"]}],
            "time": {"end": T}, "output": {"frames": 20}}


def test_affine_compatible_compression_fails_at_sigma_c_within_2_percent():
    """Elastic links, uniaxial strain along x with constraints that the affine state satisfies
    (``uniaxial_strain_x``): the stress is uniform (smallest principal stress of the elements
    with all 6 links 0.9972 to 0.9977 sigma_c one check before the break) and the nominal
    stress F/A at the first break is 0.9978 sigma_c (the issue's 2 %). The whole bar fails at
    once. The same scene with
    mls-stress gives 0.949 with a non-uniform interior (0.91-0.98 sigma_c), presumably because
    its surface elements are not force-free under a uniform stress (docs/validation.md §10.1)."""
    sim = scenes.make(uniaxial_strain_x("elastic"))
    a, lat = sim.arrays, sim.lattice
    right = lat.faces["right"]
    R = lat.section_radius
    x = a["X"][:, 0]
    columns = len(np.unique(np.round(x / R, 6)))
    area = a["volume"].sum() / (columns * np.sqrt(3.0) * R) / lat.thickness
    sim.compute_forces()
    nominal, before = [], None
    while not (a["intact"] == 0).any():
        before = a["failure.sigma"].copy()
        sim.advance(10, 0.5 * sim.dt_crit)
        nominal.append(float(np.sum(a["f"][right, 0])) / area)
        assert sim.time < 1e-4
    assert max(nominal[:-1]) / SIGMA_C == pytest.approx(1.0, abs=0.02)
    inner = np.ones(lat.n_elements, dtype=bool)
    inner[lat.faces["boundary"]] = False  # the virial of a surface element misses its links
    smin = smallest_principal(before)[inner] / -SIGMA_C
    assert smin.max() - smin.min() < 0.01
    assert set(np.unique(a["break_mode"][a["intact"] == 0])) == {2}


CASES = [("elastic", "plane-strain"), ("mls-stress", "plane-strain"),
         ("elastic", "axisymmetric"),
         pytest.param("mls-stress", "axisymmetric", marks=pytest.mark.slow)]


@pytest.mark.parametrize(("law", "space"), CASES)
def test_compressive_failure_at_sigma_c(law, space):
    nominal, at_break, mid, modes, rows, top = first_compressive_break(compression(law, space))
    assert set(modes) == {2}
    # the criterion fires at sigma_c of the stress it is given (10 steps of loading overshoot)
    assert at_break.max() == pytest.approx(1.0, abs=0.01)
    # the failed elements sit near a held face (the concentration), not mid-height
    assert np.all((rows <= 6) | (rows >= top - 6))
    assert 0.85 < nominal < 1.0
    assert 0.85 < mid < 1.0


@pytest.mark.parametrize("name", ["compression_failure", "compression_uniaxial_strain"])
def test_compression_example_runs_and_balances(name):
    """examples/compression_failure.toml and compression_uniaxial_strain.toml as shipped: the
    first breaks are compressive (the fragments' rebound later breaks links in tension too),
    the fracture bucket is booked and the balance closes within 1 % (measured -0.81 % and
    -0.02 %)."""
    from pathlib import Path

    from impactdem.config import load_scene
    from impactdem.engine import Simulation

    path = Path(__file__).resolve().parents[1] / "examples" / f"{name}.toml"
    sim = Simulation(load_scene(path))
    summary = sim.run()
    a = sim.arrays
    broken = a["intact"] == 0
    first = a["break_time"][broken] == np.nanmin(a["break_time"])
    assert set(np.unique(a["break_mode"][broken][first])) == {2}
    assert summary["energy"]["fracture"] > 0
    assert abs(summary["energy_balance_error"]) < 0.01
