"""Failure in 3D (issue 13): ``max-stress`` on the FCC lattice (eigen-solver, principal cone,
link areas, virial stress), the tension bar failing at sigma_t, uniaxial compression failure,
and fragments of 3D runs (docs/validation.md §13.12, docs/theory.md §11.7)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from impactdem.analysis import scenes, tension3d
from impactdem.errors import ModelError
from impactdem.models.failure.kernels3d import CONE_COS2, link_tension3, sym_eig3, virial_stress3
from impactdem.models.failure.max_stress import halved_axes, link_area
from impactdem.models.lattices.fcc import OFFSETS

finite = st.floats(-1e9, 1e9, allow_nan=False, allow_infinity=False)


def eig(m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    w, v = np.empty(3), np.empty((3, 3))
    sym_eig3(m[0, 0], m[1, 1], m[2, 2], m[0, 1], m[1, 2], m[0, 2], w, v)
    return w, v


def check_eig(m: np.ndarray) -> None:
    """Eigenvalues against numpy.linalg.eigh to 1e-13 of the norm (round-off of a 3 x 3
    tensor is ~1e-16 per operation, a few sweeps of rotations); eigenpairs and orthonormality to
    the same (eigenvectors of a repeated eigenvalue are any basis of its space, so they are
    checked by A v = w v rather than against numpy's)."""
    w, v = eig(m)
    scale = max(1.0, float(np.abs(m).max()))
    assert np.all(np.diff(w) >= 0.0)
    assert np.allclose(w, np.linalg.eigh(m)[0], rtol=0.0, atol=1e-13 * scale)
    assert np.allclose(m @ v, v * w, rtol=0.0, atol=1e-13 * scale)
    assert np.allclose(v.T @ v, np.eye(3), rtol=0.0, atol=1e-13)


@given(st.lists(finite, min_size=6, max_size=6))
def test_eigen_solver_matches_numpy_on_random_tensors(c):
    m = np.array([[c[0], c[3], c[5]], [c[3], c[1], c[4]], [c[5], c[4], c[2]]])
    check_eig(m)


@given(st.lists(st.floats(-1.0, 1.0), min_size=9, max_size=9), finite, finite,
       st.sampled_from(["double-low", "double-high", "triple"]))
def test_eigen_solver_on_repeated_eigenvalues(q, a, b, kind):
    """Rotated diag(a, a, b), diag(a, b, b) and a I: the cases where the analytic solution
    loses its eigenvectors."""
    Q, _ = np.linalg.qr(np.array(q).reshape(3, 3) + 3.0 * np.eye(3))
    d = {"double-low": (a, a, b), "double-high": (a, b, b), "triple": (a, a, a)}[kind]
    check_eig(Q @ np.diag(d) @ Q.T)


def test_eigen_solver_on_diagonal_and_zero_tensors():
    for m in (np.zeros((3, 3)), np.diag([3.0, -1.0, 2.0]), np.diag([1e-300, 0.0, -1e-300])):
        check_eig(m)


AXES = OFFSETS / np.linalg.norm(OFFSETS, axis=1)[:, None]  # FCC's six link axes <110>


def test_fcc_link_axes_cover_every_direction_within_45_degrees():
    """The covering angle of the six <110> axes is 45 degrees, reached at <100> (the centre of
    the cuboctahedron's square faces); <111> (triangular faces) is at 35.26 degrees. Checked on
    a dense sample of the sphere: the largest angle to the nearest axis is 45 degrees (to the
    sampling, 0.1 degree) and never more."""
    u = np.random.default_rng(1).normal(size=(200_000, 3))
    u = np.vstack([u / np.linalg.norm(u, axis=1)[:, None], np.eye(3)])
    best = np.abs(u @ AXES.T).max(axis=1)  # cos of the angle to the nearest axis
    angle = np.degrees(np.arccos(np.clip(best, -1, 1)))
    assert angle.max() == pytest.approx(45.0, abs=1e-9)  # at the three cube axes, exactly
    assert np.sort(angle)[-4] > 44.9  # sampled directions come close to it
    e111 = np.ones(3) / np.sqrt(3.0)
    assert np.degrees(np.arccos(np.abs(AXES @ e111).max())) == pytest.approx(35.264, abs=1e-3)


@given(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).filter(
    lambda v: np.linalg.norm(v) > 1e-3), st.floats(1e6, 1e9))
def test_principal_rule_has_a_link_within_the_cone_for_every_direction(e, s1):
    """Uniaxial stress s1 along any direction e: some link axis is within the 45-degree cone,
    so link_tension3 returns s1 for it (the rule cannot leave a direction unbreakable), and
    -inf for the axes outside the cone."""
    e = np.asarray(e) / np.linalg.norm(e)
    sig = np.zeros((2, 6))
    s = s1 * np.outer(e, e)
    sig[:] = [s[0, 0], s[1, 1], s[2, 2], s[0, 1], s[1, 2], s[0, 2]]
    w, v = np.empty(3), np.empty((3, 3))
    got = np.array([link_tension3(sig, 0, 1, *n, True, w, v) for n in AXES])
    inside = (AXES @ e) ** 2 >= CONE_COS2 - 1e-9
    assert inside.any()
    assert np.allclose(got[inside], s1, rtol=1e-12)
    assert np.all(got[~inside] == -np.inf)
    normal = np.array([link_tension3(sig, 0, 1, *n, False, w, v) for n in AXES])
    assert np.allclose(normal, s1 * (AXES @ e) ** 2, rtol=1e-12, atol=1e-6)


def test_principal_rule_with_a_repeated_largest_stress_takes_the_whole_plane():
    """Equibiaxial tension s in the x-y plane: every direction of that plane is principal, so
    the in-plane links (1, +-1, 0) and the four at 45 degrees to it qualify."""
    sig = np.array([[1e8, 1e8, 0, 0, 0, 0]] * 2, dtype=float)
    w, v = np.empty(3), np.empty((3, 3))
    got = np.array([link_tension3(sig, 0, 1, *n, True, w, v) for n in AXES])
    assert np.allclose(got, 1e8)  # (n . plane)^2 = 1 for (1, +-1, 0), 1/2 for the others


def box_sim(law: str = "paper-3d", across: int = 4, **failure):
    return scenes.make(tension3d.bar(law, across=across, **failure))


@pytest.mark.parametrize("across", [4, 8])
def test_link_areas_tile_the_box_once_per_family_and_give_the_volume_tensor(across):
    """A_l = 2 sqrt(2) R^2 w_l (theory §11.7): the links of each of the six families have
    volumes A_l L_l that sum to the body's volume (one link per family and cell; the faces'
    half-weighted links make up for the halved cells), hence sum_l A_l L_l n (x) n = 2 V I, the
    3D counterpart of the hexagonal (3/2) V I. Exact for a box of whole grid steps, to
    round-off (1e-12)."""
    lat = box_sim(across=across).lattice
    X, links = lat.positions, lat.links
    d = X[links[:, 1]] - X[links[:, 0]]
    L = np.linalg.norm(d, axis=1)
    n = d / L[:, None]
    vol = link_area(lat) * L
    V = float(lat.volume.sum())
    assert V == pytest.approx(4.0 * tension3d.W ** 3, rel=1e-12)
    family = np.argmax(np.abs(n @ AXES.T), axis=1)
    assert np.allclose(np.bincount(family, weights=vol, minlength=6), V, rtol=1e-12)
    T = np.einsum("l,li,lj->ij", vol, n, n)
    assert np.allclose(T, 2.0 * V * np.eye(3), rtol=0.0, atol=1e-12 * V)
    bulk = link_area(lat) == link_area(lat).max()
    assert np.allclose(vol[bulk], lat.cell_volume, rtol=1e-12)  # V_l = V_cell in the bulk


def test_virial_stress_of_an_affine_state_is_the_lattice_stress_everywhere():
    """paper-3d box at a uniform strain: the virial stress is the same in every cell, the
    halved face, edge and corner cells included (mirror completion; without it a corner shows
    a shear of ~40 % of sigma_zz), and equals the axial force over the section."""
    sim = box_sim(across=4)
    a, lat = sim.arrays, sim.lattice
    nu_100 = 5.0 / 19.0  # C12 / (C11 + C12) of the paper-3d lattice at nu = 0.2 (theory §11.2)
    F = np.diag([1 - nu_100 * 1e-4, 1 - nu_100 * 1e-4, 1 + 1e-4])
    a["x"][:] = a["X"] @ F.T
    sim.compute_forces()
    sig = np.zeros((lat.n_elements, 6))
    none = (np.zeros((1, 6, 6)), np.zeros(lat.n_elements, dtype=np.int64))  # no T correction
    virial_stress3(a["x"], a["links"], a["intact"], a["link_f"], a["volume"], halved_axes(lat),
                   *none, sig, a["failure.virial_schedule"])
    # what the failure criterion runs (the surface correction of virial3d included): the same
    sim.module.failure(0.0, 0.0, *sim.args())
    assert np.allclose(a["failure.sigma"], sig, rtol=0.0, atol=1e-9 * np.abs(sig).max())
    top = lat.faces["zmax"]
    axial = -float(a["f"][top, 2].sum()) / tension3d.W ** 2
    # uniform to round-off; equal to the nominal (force / reference section) to the strain
    # 1e-4 (the virial takes current link vectors over reference volumes)
    assert np.ptp(sig[:, 2]) < 1e-9 * axial
    assert sig[:, 2].mean() == pytest.approx(axial, rel=2e-4)
    assert np.abs(sig[:, [0, 1, 3, 4, 5]]).max() < 1e-5 * axial
    corner = np.flatnonzero(halved_axes(lat) == 7)
    assert corner.size == 8
    raw = np.zeros_like(sig)
    virial_stress3(a["x"], a["links"], a["intact"], a["link_f"], a["volume"],
                   np.zeros(lat.n_elements, dtype=np.int64), *none, raw,
                   a["failure.virial_schedule"])
    assert np.abs(raw[corner, 5]).max() > 0.2 * axial  # what the completion removes


def test_curved_surface_cells_read_a_uniform_strain_as_the_bulk():
    """The alumina cylinder (whole cylinder-3d, paper-3d) at the affine field of uniaxial
    compression: every cell's criterion stress equals the bulk's (models/failure/virial3d.py);
    the uncorrected virial of the curved-surface cells reads 0.2-1.0 of the bulk's sigma_zz and
    a principal tension (measured up to +0.09 E eps), where the weakest links broke first."""
    from impactdem.analysis import pcff3d

    cfg = pcff3d.PCFF3DConfig(section_radius=5e-4, tensile_strength=1e13,
                              compressive_strength=1e14, weibull_modulus=0.0)
    data = pcff3d.pcff3d_scene(cfg)
    data["boundary"] = []
    del data["contact"]
    sim = scenes.make(data)
    a, lat = sim.arrays, sim.lattice
    eps, nu = 1e-4, data["material"]["poisson_ratio"]
    a["x"][:] = a["X"] * np.array([1.0 + nu * eps, 1.0 + nu * eps, 1.0 - eps])
    sim.compute_forces()
    sim.module.failure(0.0, 0.0, *sim.args())
    sig = a["failure.sigma"]
    star = np.bincount(lat.links.ravel(), minlength=lat.n_elements)
    bulk = star == 12
    zz = sig[bulk, 2].mean()
    assert np.ptp(sig[bulk, 2]) < 1e-6 * abs(zz)
    # corrected surface cells: the bulk's stress to the strain's second order (1e-4), the
    # few cells the correction leaves to the mirror rule (edges whose stars cannot see all six
    # components) within 1 %
    assert np.abs(sig[~bulk, 2] / zz - 1.0).max() < 1e-2
    mats = sig[:, [0, 3, 5, 3, 1, 4, 5, 4, 2]].reshape(-1, 3, 3)
    assert np.linalg.eigvalsh(mats)[:, 2].max() < 0.0  # no cell reads a tension
    assert a["failure.use_T"].sum() > 0.2 * (~bulk).sum()


def test_cohesive_is_refused_in_3d_by_name():
    data = tension3d.bar("paper-3d")
    data["failure"] = {"model": "cohesive", "tensile_strength": 1e8,
                       "compressive_strength": 1e9, "fracture_energy": 40.0}
    with pytest.raises(ModelError, match="failure.model.*max-stress"):
        scenes.make(data)


@pytest.mark.parametrize("law", ["paper-3d", "mls-stress-3d"])
def test_max_stress_reads_the_right_stress_in_3d(law):
    sim = box_sim(law)
    want = "element Cauchy" if law == "mls-stress-3d" else "virial"
    assert want in sim.derived["failure (max-stress): criterion"]
    assert sim.derived["failure (max-stress): hoop cracking"] == "off (3D)"


# -- the 3D bar to failure (uniform strength m = 0; docs/validation.md §13.12) -----------------
# Band of the nominal stress at the first break: [0.98, 1.0] of the strength. paper-3d's uniform
# state is exact in every cell (test above), so only the loading dynamics remain (measured
# 0.991-0.999, K = 4-12, 40 transits); mls-stress-3d's face and edge cells carry 0.6-1.3 % more
# than the nominal (nodal integration at the surface, measured mid-load), measured 0.983-0.990
# in tension and 0.985-0.987 in compression at K = 6-8. The 2D affine-grip band is the same 2 %
# (validation §9.1).
BAND = (0.98, 1.0)


@pytest.mark.parametrize("law", ["paper-3d", "mls-stress-3d"])
def test_tension_bar_fails_at_sigma_t_normal_to_the_load(law):
    """Both end faces driven axially (frictionless): the first breaks come at sigma_t within
    2 %, in tension, and only in the four link families at 45 degrees to the load (|n_z| =
    1/sqrt(2): the links a crack plane normal to the load cuts; none of the two families in
    such a plane)."""
    r = tension3d.first_break(tension3d.bar(law, across=6))
    assert BAND[0] <= r["peak"] / tension3d.SIGMA_T <= BAND[1]
    assert set(r["modes"].tolist()) == {1}
    assert np.allclose(np.abs(r["normals"][:, 2]), 2 ** -0.5, atol=1e-9)


@pytest.mark.parametrize("law", ["paper-3d", "mls-stress-3d"])
def test_compression_bar_fails_at_sigma_c_in_element_mode(law):
    """The same bar pushed (sigma_c = 3 sigma_t): elements lose their links when the smallest
    principal stress passes -sigma_c, at the nominal sigma_c within 2 % (measured 0.9997
    paper-3d, 0.987 mls-stress-3d at K = 6), and nothing breaks in tension first."""
    sc = 3.0 * tension3d.SIGMA_T
    r = tension3d.first_break(tension3d.bar(law, across=6, sign=-1.0, strength=sc,
                                            compressive=sc))
    assert BAND[0] <= r["peak"] / sc <= BAND[1]
    assert set(r["modes"].tolist()) == {2}


def run_dataset(sim):
    """The variables fragments() reads, as a 3D run file has them (one frame: now)."""
    import xarray as xr

    a = sim.arrays
    return xr.Dataset(
        {"link_elements": (("link", "pair"), a["links"]), "mass": ("element", a["mass"]),
         "volume": ("element", a["volume"]),
         "position": (("time", "element", "axis"), a["x"][None]),
         "velocity": (("time", "element", "axis"), a["v"][None]),
         "break_time": ("link", a["break_time"])},
        coords={"time": [sim.time], "axis": ["x", "y", "z"]}, attrs={"space": "3d"})


def test_clamped_bar_comes_apart_in_two_pieces_across_one_plane():
    """paper-3d, bottom face clamped (all components: its lateral contraction held, the stress
    raiser of a real grip), top face pulled: the first separation splits the bar in exactly two
    fragments, and every link between them crosses one and the same plane normal to the load
    (the layer next to the grip). fragments() on it: 2 fragments whose masses sum to the
    body's (round-off), sizes the volume-equivalent sphere diameters (6 V / pi)^(1/3), centres
    of mass on either side of the crack, and the section sizes undefined (NaN) in 3D."""
    from impactdem.analysis.fragments import fragment_labels, fragments

    data = tension3d.bar("paper-3d", across=4)
    data["boundary"][0]["components"] = ["all"]
    r = tension3d.first_break(data)
    sim, a = r["sim"], r["sim"].arrays
    lab = fragment_labels(a["mass"].size, a["links"], a["intact"].astype(bool))
    while lab.max() == 0:
        sim.advance(10, 0.5 * sim.dt_crit)
        lab = fragment_labels(a["mass"].size, a["links"], a["intact"].astype(bool))
        assert sim.time < data["time"]["end"], "the bar did not separate"
    assert lab.max() == 1
    L = a["links"][a["intact"] == 0]
    sep = L[lab[L[:, 0]] != lab[L[:, 1]]]
    z = np.sort(a["X"][sep, 2], axis=1)  # (links, lower and upper end)
    assert np.ptp(z[:, 0]) == 0.0 and np.ptp(z[:, 1]) == 0.0  # one layer between two planes
    assert np.all(z[:, 1] > z[:, 0])
    crack = float(z.mean())
    fr = fragments(run_dataset(sim))
    assert fr.sizes["fragment"] == 2
    assert float(fr["mass"].sum()) == pytest.approx(float(a["mass"].sum()), rel=1e-12)
    assert np.allclose(fr["size"], np.cbrt(6.0 * fr["volume"] / np.pi))
    cz = np.sort(fr["centroid"].sel(axis="z").values)
    assert cz[0] < crack < cz[1]
    assert np.all(np.isnan(fr["section_size"]))


def test_fragments_and_vtk_of_a_3d_run_from_the_command_line(tmp_path):
    """examples/tension_failure_3d.toml at K = 4 through `impactdem run`, `impactdem fragments`
    and `impactdem export`: the flawless bar comes apart in its 17 element planes (every layer
    broke at sigma_t), the fragment masses sum to the body's, and the ParaView export shows the
    3D positions and the fragment id of every element."""
    import meshio
    from click.testing import CliRunner

    from impactdem.analysis.fragments import fragments
    from impactdem.cli import main
    from impactdem.io.netcdf import open_run

    scene = tension3d.EXAMPLE
    out = tmp_path / "bar.nc"
    r = CliRunner().invoke(main, ["run", str(scene), "--output", str(out),
                                  "--set", "lattice.elements_across=4"])
    assert r.exit_code == 0, r.output
    r = CliRunner().invoke(main, ["fragments", str(out)])
    assert r.exit_code == 0, r.output
    assert "fragments: 17" in r.output
    ds = open_run(out)
    fr = fragments(ds)
    assert float(fr["mass"].sum()) == pytest.approx(float(ds["mass"].sum()), rel=1e-12)
    z = np.sort(fr["centroid"].sel(axis="z").values)
    assert np.allclose(np.diff(z), np.diff(z).mean(), rtol=0.05)  # one slab per plane
    vtk = tmp_path / "vtk"
    r = CliRunner().invoke(main, ["export", str(out), "--vtk", str(vtk)])
    assert r.exit_code == 0, r.output
    mesh = meshio.read(sorted(vtk.glob("*.vtu"))[-1])
    assert np.allclose(mesh.points, ds["position"].isel(time=-1).values)
    assert np.array_equal(mesh.point_data["fragment"].astype(np.int64), fr["label"].values)


@pytest.mark.slow
def test_weibull_first_break_falls_with_volume_as_the_weakest_link_law():
    """paper-3d bars of side 1 and 4 mm at the same grid step (volumes 1 : 64), Weibull m = 10
    with V0 fixed, 12 seeds each: the mean nominal stress at the first break is the weakest-link
    mean sigma_t Gamma(1 + 1/m) S^(-1/m) (S the eligible links' summed V_l / V0, benchmarks/
    tension_3d_weibull.py) within 3 standard errors, and the large bar is weaker by that law's
    factor (64^(-1/10) = 0.66 for similar bars; measured 0.62 -> 0.41 sigma_t, 16 seeds,
    docs/validation.md §13.13). ~10 CPU-s."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "tension_3d_weibull.py"
    spec = importlib.util.spec_from_file_location("tension_3d_weibull", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    small, large = (bench.study(w, 10.0, 12) for w in (1e-3, 4e-3))
    for r in (small, large):
        assert abs(r["mean"] - r["predicted"]) < 3.0 * r["sem"]
    ratio = large["mean"] / small["mean"]
    err = ratio * math.hypot(small["sem"] / small["mean"], large["sem"] / large["mean"])
    assert abs(ratio - large["predicted"] / small["predicted"]) < 3.0 * err
    assert ratio < 0.8  # clearly weaker: the size effect is seen, not within the noise
