"""The 3D foundation (issue 13): FCC lattice on box, cylinder and sphere, symmetry planes.

Tolerances: sums of ~1e3 cell volumes and positions are exact in exact arithmetic (1e-12
relative covers round-off); curved bodies have a surface-layer volume error that must shrink
with the spacing h (asserted as a bound proportional to h / size).
"""

import itertools
import math

import numpy as np
import pytest

from impactdem.analysis import scenes, three_d
from impactdem.errors import SceneError
from impactdem.models.lattices.fcc import FCC
from impactdem.models.shapes3d import Box, Cylinder3D, Sphere

MM = 1e-3


def test_box_is_tiled_exactly_and_links_are_the_fcc_neighbours():
    box = Box(lx=4 * MM, ly=3 * MM, lz=5 * MM, x0=-1 * MM, y0=2 * MM)
    lat = FCC(elements_across=8).build(box)
    h = lat.spacing
    assert h == pytest.approx(0.5 * MM)
    assert lat.volume.sum() == pytest.approx(box.volume, rel=1e-12)
    assert lat.section_radius == pytest.approx(h / math.sqrt(2.0), rel=1e-15)
    d = np.linalg.norm(lat.positions[lat.links[:, 1]] - lat.positions[lat.links[:, 0]], axis=1)
    assert np.allclose(d, 2 * lat.section_radius, rtol=1e-12)
    assert np.all(lat.links[:, 0] < lat.links[:, 1])
    assert len({tuple(p) for p in lat.links.tolist()}) == lat.n_links
    count = np.bincount(lat.links.ravel(), minlength=lat.n_elements)
    interior = np.setdiff1d(np.arange(lat.n_elements), lat.faces["boundary"])
    assert interior.size > 0 and np.all(count[interior] == 12)
    # no two element spheres of radius R overlap
    from scipy.spatial import cKDTree
    pairs = cKDTree(lat.positions).query_pairs(2 * lat.section_radius * (1 - 1e-9))
    assert not pairs
    # faces: the six planes; corner cells are eighths, edge quarters, face halves
    for a, name in enumerate("xyz"):
        lo = lat.positions[lat.faces[f"{name}min"], a]
        assert np.allclose(lo, box.origin[a])
    corner = np.flatnonzero(np.all(np.isclose(lat.positions, box.origin), axis=1))
    assert lat.volume[corner] == pytest.approx([lat.cell_volume / 8])


def test_uniform_strain_energy_is_volume_times_the_cubic_energy_density():
    """The link weights (1/2 in the box faces) make the lattice energy of a uniform strain
    exactly V W(eps) with the cubic constants of docs/theory.md §11.2 (rel. 1e-5: the normal
    spring acts on the exact stretch, O(eps) = 1e-6 from the linearisation)."""
    from impactdem.models.links.paper3d import cubic_constants, normal_stiffness, shear_ratio

    nu = 0.1
    data = _box_scene(nu, lx=3, ly=2, lz=4)
    sim = scenes.make(data)
    lat = sim.lattice
    rng = np.random.default_rng(3)
    eps = rng.standard_normal((3, 3)) * 1e-6
    eps = 0.5 * (eps + eps.T)
    sim.arrays["x"][:] = lat.positions @ (np.eye(3) + eps).T
    sim.compute_forces()
    U = sim.energies()["elastic"]
    E = scenes.ELASTIC["youngs_modulus"]
    kn = normal_stiffness(E, nu, 2 * lat.section_radius)
    c11, c12, c44 = cubic_constants(kn, shear_ratio(nu) * kn, lat.spacing)
    d = np.diag(eps)
    W = (0.5 * c11 * np.sum(d ** 2) + c12 * (d[0] * d[1] + d[1] * d[2] + d[2] * d[0])
         + 2 * c44 * (eps[0, 1] ** 2 + eps[1, 2] ** 2 + eps[0, 2] ** 2))
    assert U == pytest.approx(lat.volume.sum() * W, rel=1e-5)


def _box_scene(nu, lx=2, ly=2, lz=2, n=4, **extra):
    data = {"name": "box", "body": {"shape": "box", "lx": lx * MM, "ly": ly * MM, "lz": lz * MM},
            "lattice": {"model": "fcc", "elements_across": n * lx},
            "material": dict(scenes.ELASTIC, poisson_ratio=nu),
            "link_law": {"model": "paper-3d"}, "time": {"end": 1e-6},
            "health": {"inversion": "off"}, "output": {"frames": 1}, "allow_unstable": True}
    data.update(extra)
    return data


@pytest.mark.parametrize("shape, exact", [
    (lambda: Cylinder3D(radius=2 * MM, length=6 * MM), math.pi * 4 * 6 * MM ** 3),
    (lambda: Cylinder3D(radius=2 * MM, length=6 * MM, symmetry=("x", "y")),
     math.pi * 4 * 6 * MM ** 3 / 4),
    (lambda: Sphere(radius=2 * MM), 4 / 3 * math.pi * 8 * MM ** 3),
    (lambda: Sphere(radius=2 * MM, symmetry=("x", "y", "z")), 4 / 3 * math.pi * 8 * MM ** 3 / 8),
])
def test_curved_bodies_volume_error_shrinks_with_the_spacing(shape, exact):
    """The centre rule alone (clip_volume off): centres inside, cells cut only by planes
    through their centres: the error is a surface layer, bounded by (surface / volume) x h / 2
    and shrinking as h does."""
    s = shape()
    assert s.volume == pytest.approx(exact, rel=1e-12)
    errors = []
    for n in (4, 8, 16):
        lat = FCC(elements_across=n, clip_volume=False).build(s)
        assert np.all(s.contains(lat.positions, tol=1e-9 * lat.spacing))
        err = abs(lat.volume.sum() / exact - 1.0)
        radius = 2 * MM
        assert err <= 3.0 / radius * lat.spacing / 2, (n, err)
        errors.append(err)
    assert errors[2] < errors[0]


def test_quarter_cylinder_faces_and_symmetry_cells():
    lat = FCC(elements_across=4).build(Cylinder3D(radius=2 * MM, length=4 * MM,
                                                   symmetry=("x", "y")))
    X, h = lat.positions, lat.spacing
    sx, sy = lat.faces["symmetry-x"], lat.faces["symmetry-y"]
    assert np.allclose(X[sx, 0], 0.0) and np.allclose(X[sy, 1], 0.0)
    on_axis = np.intersect1d(sx, sy)
    inner_axis = on_axis[(X[on_axis, 2] > 1e-9 * h) & (X[on_axis, 2] < 4 * MM - 1e-9 * h)]
    assert inner_axis.size and np.allclose(lat.volume[inner_axis], lat.cell_volume / 4)
    # links lying in a symmetry plane carry half weight, no link lies in both
    a, b = lat.links[:, 0], lat.links[:, 1]
    in_x = np.isin(a, sx) & np.isin(b, sx)
    assert np.all(lat.link_weight[in_x] == 0.5)
    assert np.all(lat.link_weight[~in_x & ~(np.isin(a, sy) & np.isin(b, sy))
                                  & ~np.isin(a, lat.faces["zmin"])
                                  & ~np.isin(a, lat.faces["zmax"])] == 1.0)


def _moments(n):
    d = np.eye(3)
    T = np.einsum("ai,aj,ak,al->ijkl", n, n, n, n)
    iso = len(n) / 15 * (np.einsum("ij,kl->ijkl", d, d) + np.einsum("ik,jl->ijkl", d, d)
                         + np.einsum("il,jk->ijkl", d, d))
    return n.T @ n, np.linalg.norm(T - iso) / np.linalg.norm(iso)


def test_fcc_against_hcp_link_direction_moments():
    """The check the brief asked for (is FCC easier to make isotropic?): both have the
    isotropic second moment 4 I (so the same orientation mean); the fourth moment deviates from
    isotropy by 0.204 (FCC, sqrt(6)/12 exactly) and 0.104 (ideal HCP): HCP is the more
    isotropic of the two. docs/validation.md §13.1."""
    lat = FCC(elements_across=4).build(Box(lx=2 * MM, ly=2 * MM, lz=2 * MM))
    centre = np.flatnonzero(np.all(np.abs(lat.positions - 1 * MM) < 1e-12, axis=1))[0]
    nb = lat.links[(lat.links == centre).any(axis=1)]
    other = np.where(nb[:, 0] == centre, nb[:, 1], nb[:, 0])
    n_fcc = lat.positions[other] - lat.positions[centre]
    n_fcc /= np.linalg.norm(n_fcc, axis=1)[:, None]
    assert n_fcc.shape == (12, 3)
    c = math.sqrt(8 / 3)
    b = [(0.5, 0.5 / math.sqrt(3)), (-0.5, 0.5 / math.sqrt(3)), (0.0, -1 / math.sqrt(3))]
    n_hcp = np.array([(math.cos(t), math.sin(t), 0.0) for t in np.arange(6) * math.pi / 3]
                     + [(x, y, s * c / 2) for x, y in b for s in (1, -1)])
    assert np.allclose(np.linalg.norm(n_hcp, axis=1), 1.0)
    m2_fcc, dev_fcc = _moments(n_fcc)
    m2_hcp, dev_hcp = _moments(n_hcp)
    assert np.allclose(m2_fcc, 4 * np.eye(3)) and np.allclose(m2_hcp, 4 * np.eye(3))
    assert dev_fcc == pytest.approx(math.sqrt(6) / 12, rel=1e-12)
    assert dev_hcp == pytest.approx(0.1039, abs=1e-4)
    assert dev_hcp < dev_fcc


def test_quarter_model_is_the_exact_quarter_of_the_whole_cylinder():
    """Under a mirror-symmetric displacement the quarter's forces equal the whole cylinder's on
    interior elements and half of them (per plane) on the symmetry planes (their cells and
    in-plane links are halved), and a symmetric dynamic run of the quarter with symmetry-plane
    conditions follows the whole cylinder to round-off (1e-9 of the displacement)."""
    body = {"shape": "cylinder-3d", "radius": 1.5 * MM, "length": 3 * MM}
    full = scenes.make(_box_scene(0.2, body=body, lattice={"model": "fcc",
                                                           "elements_across": 3}))
    qbody = dict(body, symmetry=["x", "y"])
    quarter = scenes.make(_box_scene(
        0.2, body=qbody, lattice={"model": "fcc", "elements_across": 3},
        boundary=[{"model": "symmetry-plane", "axis": "x"},
                  {"model": "symmetry-plane", "axis": "y"}]))
    Xf, Xq = full.lattice.positions, quarter.lattice.positions
    key = {tuple(np.round(p / MM, 9)): i for i, p in enumerate(Xf)}
    match = np.array([key[tuple(np.round(p / MM, 9))] for p in Xq])
    assert np.allclose(quarter.lattice.volume * 0 + full.lattice.volume[match]
                       * 0.5 ** ((np.abs(Xq[:, :2]) < 1e-12).sum(axis=1)),
                       quarter.lattice.volume, rtol=1e-12)
    for sim in (full, quarter):
        sim.arrays["x"][:] = sim.arrays["X"] + three_d.mirror_symmetric_field(sim.arrays["X"])
    ff, fq = full.compute_forces()[match], quarter.compute_forces()
    planes = (np.abs(Xq[:, :2]) < 1e-12)
    scale = np.abs(ff).max()
    for a in range(3):
        expect = ff[:, a] * 0.5 ** planes.sum(axis=1)
        free = ~planes[:, a] if a < 2 else np.ones(len(Xq), bool)
        assert np.abs(fq[free, a] - expect[free]).max() <= 1e-10 * scale
    # dynamics: start both from the symmetric state at rest, same fixed step
    dt = 0.5 * min(full.dt_crit, quarter.dt_crit)
    full.advance(200, dt)
    quarter.advance(200, dt)
    u = np.abs(full.arrays["x"] - full.arrays["X"]).max()
    assert np.abs(quarter.arrays["x"] - full.arrays["x"][match]).max() <= 1e-9 * u


def test_three_d_models_refuse_two_d_bodies_and_vice_versa():
    data = _box_scene(0.2)
    with pytest.raises(SceneError, match="fcc lattice fills 3D shapes"):
        scenes.make(data, body={"shape": "rectangle", "width": 1e-3, "height": 1e-3})
    with pytest.raises(SceneError, match="a 3D body needs a 3D lattice"):
        scenes.make(data, lattice={"model": "hexagonal", "elements_across": 4})
    with pytest.raises(SceneError, match="for 3D lattices"):
        scenes.make(scenes.patch("paper-3d", 0.2))
    with pytest.raises(SceneError, match="not a plane normal to x"):
        scenes.make(data, boundary=[{"model": "symmetry-plane", "axis": "x",
                                     "face": "boundary"}])
    with pytest.raises(SceneError, match="body.velocity"):
        scenes.make(data, initial={"velocity": [1.0, 0.0]})
    with pytest.raises(SceneError, match="symmetry"):
        scenes.make(data, body={"shape": "cylinder-3d", "radius": 1e-3, "length": 1e-3,
                                "symmetry": ["w"]})


def test_body_velocity_is_the_initial_velocity_of_a_3d_body():
    sim = scenes.make(_box_scene(0.2), body={"shape": "box", "lx": 2 * MM, "ly": 2 * MM,
                                             "lz": 2 * MM, "velocity": [1.0, -2.0, 3.0]})
    assert np.all(sim.arrays["v"] == np.array([1.0, -2.0, 3.0]))
    assert sim.arrays["f"].shape == (sim.lattice.n_elements, 3)


def test_lattice_is_deterministic_and_the_grid_is_cubic():
    s = Sphere(radius=1 * MM, cx=0.3 * MM, symmetry=("z",))
    a, b = FCC(elements_across=5).build(s), FCC(elements_across=5).build(s)
    for name in ("positions", "volume", "links", "link_weight"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    g = (a.positions - np.asarray(s.origin)) / a.spacing
    assert np.allclose(g, np.round(g), atol=1e-9)
    assert np.all(np.round(g).sum(axis=1) % 2 == 0)
    assert list(itertools.islice(sorted(a.faces), 0, None))  # faces exist


def test_fit_volume_scales_only_the_curved_surface_layer():
    s = Cylinder3D(radius=2 * MM, length=6 * MM, symmetry=("x", "y"))
    plain = FCC(elements_across=8).build(s)
    fit = FCC(elements_across=8, fit_volume=True).build(s)
    assert fit.volume.sum() == pytest.approx(s.volume, rel=1e-12)
    changed = ~np.isclose(fit.volume, plain.volume, rtol=1e-14, atol=0.0)
    count = np.bincount(plain.links.ravel(), minlength=plain.n_elements)
    assert np.all(count[changed] < 12)
    assert np.allclose(fit.volume[changed] / plain.volume[changed],
                       fit.volume[changed][0] / plain.volume[changed][0])
    box = Box(lx=2 * MM, ly=2 * MM, lz=2 * MM)
    assert np.array_equal(FCC(elements_across=4, fit_volume=True).build(box).volume,
                          FCC(elements_across=4).build(box).volume)


@pytest.mark.parametrize("make", [
    lambda sym: Cylinder3D(radius=2 * MM, length=3 * MM, symmetry=sym),
    lambda sym: Sphere(radius=2 * MM, symmetry=sym + ("z",) if sym else sym),
])
def test_clipped_cells_partition_the_body(make):
    """clip_volume (default): the cells near the curved surface hold the body's points nearest
    to their centre. Cells with all 12 neighbours keep exactly 2 h^3 (the sampling grid is
    invariant under the lattice translations); the quarter (eighth) is exactly the whole body's
    share (the grid is mirror-symmetric about the cut planes; 1e-12 covers round-off); the
    volumes sum to the body's within 0.5 % at 4 steps across (measured: cylinder +0.34 %, sphere
    +0.09 %; the sampling error of the surface at h/8), far inside the centre rule's -6.5 % /
    +3.0 %."""
    whole, cut = make(()), make(("x", "y"))
    a, c = FCC(elements_across=4).build(whole), FCC(elements_across=4).build(cut)
    plain = FCC(elements_across=4, clip_volume=False).build(whole)
    assert abs(a.volume.sum() / whole.volume - 1.0) < 0.005
    assert abs(a.volume.sum() / whole.volume - 1.0) < \
        0.2 * abs(plain.volume.sum() / whole.volume - 1.0)
    full = np.bincount(a.links.ravel(), minlength=a.n_elements) == 12
    assert np.allclose(a.volume[full], a.cell_volume, rtol=1e-12, atol=0.0)
    assert c.volume.sum() == pytest.approx(a.volume.sum() / 2 ** len(cut.symmetry), rel=1e-12)
    key = {tuple(np.round(p / MM, 9)): i for i, p in enumerate(a.positions)}
    match = np.array([key[tuple(np.round(p / MM, 9))] for p in c.positions])
    expect = a.volume[match] * 0.5 ** _cut_planes(c.positions, cut)
    assert np.allclose(c.volume, expect, rtol=1e-12, atol=0.0)


def _cut_planes(X, shape) -> np.ndarray:
    """Number of the shape's symmetry planes each point lies on."""
    out = np.zeros(X.shape[0], dtype=int)
    for a, pos in shape.symmetry_planes().items():
        out += np.abs(X[:, "xyz".index(a)] - pos) < 1e-9 * MM
    return out
