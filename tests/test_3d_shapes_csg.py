"""3D shapes (issue 13): convex polyhedra (half-spaces) and unions / differences of the 3D
primitives (``csg-3d``), with exact symmetry cuts.

Volume tolerances: faces on lattice planes are exact (cells halved on axis-normal planar faces,
or resampled on a grid whose sample planes never lie on lattice planes): 1e-12; curved and
slanted faces carry the clip_volume sampling error of the lattice (docs/validation.md §13.1:
0.34 / 0.19 / 0.01 % for a cylinder at 4 / 8 / 16 steps), asserted within 0.5 % at 8 steps
(measured 0.097 % for a sphere minus a box, 0.098 % for an octahedron).
"""

import math

import numpy as np
import pytest

from impactdem.analysis import scenes, three_d
from impactdem.models.shapes3d import Csg3D, Polyhedron
from impactdem.params import ParamError

MM = 1e-3
R = 2 * MM


def _sim(body, n=8, **extra):
    data = three_d.box_scene("mls-stress-3d", 0.3)
    data["body"] = body
    data["lattice"] = {"model": "fcc", "elements_across": n}
    data.update(extra)
    return scenes.make(data)


SPHERE_MINUS_OCTANT = {"shape": "csg-3d", "parts": [
    {"shape": "sphere", "radius": R},
    {"shape": "box", "lx": 2 * R, "ly": 2 * R, "lz": 2 * R, "op": "difference"}]}


def test_sphere_minus_a_box_has_seven_eighths_of_the_sphere_volume():
    sim = _sim(SPHERE_MINUS_OCTANT)
    V = 7 / 8 * 4 / 3 * math.pi * R ** 3
    assert sim.lattice.volume.sum() == pytest.approx(V, rel=5e-3)
    X = sim.lattice.positions
    tol = 1e-9 * R
    assert not np.any(np.all(X > tol, axis=1))  # no element in the removed octant
    assert np.linalg.norm(X, axis=1).max() <= R * (1 + 1e-9)
    assert sim.scene.shape.volume == pytest.approx(V, rel=5e-3)  # the sampled estimate


def test_union_of_two_overlapping_boxes_is_exact():
    """2 x 1 x 1 mm and 1 x 2 x 1 mm overlapping in 1 mm^3 (faces on lattice planes): 3 mm^3
    exactly, and the re-entrant edge's cells get three quarters of a cell."""
    sim = _sim({"shape": "csg-3d", "parts": [
        {"shape": "box", "lx": 2 * MM, "ly": 1 * MM, "lz": 1 * MM},
        {"shape": "box", "lx": 1 * MM, "ly": 2 * MM, "lz": 1 * MM, "x0": 0.5 * MM}]})
    assert sim.lattice.volume.sum() == pytest.approx(3 * MM ** 3, rel=1e-12)
    X = sim.lattice.positions
    h = sim.lattice.spacing
    edge = (np.abs(X[:, 0] - 0.5 * MM) < 1e-9 * h) & (np.abs(X[:, 1] - MM) < 1e-9 * h) \
        & (X[:, 2] > 0.5 * h) & (X[:, 2] < MM - 0.5 * h)
    assert edge.any()
    assert np.allclose(sim.lattice.volume[edge], 0.75 * 2 * h ** 3, rtol=1e-12)


def test_cube_as_a_polyhedron_is_the_box():
    a = 1.5 * MM
    faces = [[1, 0, 0, a], [-1, 0, 0, 0], [0, 2, 0, 2 * a], [0, -1, 0, 0], [0, 0, 1, a],
             [0, 0, -1, 0]]
    poly = _sim({"shape": "polyhedron", "faces": faces})
    box = _sim({"shape": "box", "lx": a, "ly": a, "lz": a})
    assert poly.lattice.volume.sum() == pytest.approx(a ** 3, rel=1e-12)
    assert poly.scene.shape.volume == pytest.approx(a ** 3, rel=1e-12)
    assert np.array_equal(poly.lattice.links, box.lattice.links)
    assert np.allclose(poly.lattice.positions, box.lattice.positions, rtol=0, atol=1e-15)
    assert np.allclose(poly.lattice.volume, box.lattice.volume, rtol=1e-12)
    assert np.array_equal(poly.lattice.link_weight, box.lattice.link_weight)


def test_octahedron_slanted_faces_within_the_lattice_tolerance():
    a = 1.5 * MM
    faces = [[sx, sy, sz, a] for sx in (1, -1) for sy in (1, -1) for sz in (1, -1)]
    sim = _sim({"shape": "polyhedron", "faces": faces})
    V = 4 / 3 * a ** 3
    assert sim.scene.shape.volume == pytest.approx(V, rel=1e-12)
    assert sim.lattice.volume.sum() == pytest.approx(V, rel=5e-3)
    assert np.abs(sim.lattice.positions).sum(axis=1).max() <= a * (1 + 1e-9)


HOLLOW = {"shape": "csg-3d", "parts": [
    {"shape": "sphere", "radius": R},
    {"shape": "cylinder-3d", "radius": 0.5 * R, "length": 2 * R, "z0": -R, "op": "difference"}]}


def test_symmetry_cuts_of_a_csg_body_are_exact():
    """A sphere with a bore along z, whole and cut by x = 0, y = 0 (a quarter) and by z = 0 too
    (an eighth): the cut models' volumes are exactly their share of the whole's, the cut faces
    are named, and the quarter's forces under a mirror-symmetric displacement are the whole
    body's (halved on each plane) to round-off."""
    whole = _sim(HOLLOW)
    quarter = _sim(dict(HOLLOW, symmetry=["x", "y"]),
                   boundary=[{"model": "symmetry-plane", "axis": "x"},
                             {"model": "symmetry-plane", "axis": "y"}])
    eighth = _sim(dict(HOLLOW, symmetry=["x", "y", "z"]))
    Vw = whole.lattice.volume.sum()
    # the sphere's poles touch the ends of the bore: centres there own none of the body and
    # the lattice leaves them out (no massless element)
    assert whole.lattice.volume.min() > 0.05 * 2 * whole.lattice.spacing ** 3
    assert not np.any(np.hypot(*whole.lattice.positions[:, :2].T) < 0.5 * R - 1e-9 * R)
    assert 4 * quarter.lattice.volume.sum() == pytest.approx(Vw, rel=1e-12)
    assert 8 * eighth.lattice.volume.sum() == pytest.approx(Vw, rel=1e-12)
    assert {"symmetry-x", "symmetry-y"} <= set(quarter.lattice.faces)
    Xw, Xq = whole.lattice.positions, quarter.lattice.positions
    key = {tuple(np.round(p / MM, 9)): i for i, p in enumerate(Xw)}
    match = np.array([key[tuple(np.round(p / MM, 9))] for p in Xq])
    for sim in (whole, quarter):
        sim.arrays["x"][:] = sim.arrays["X"] + three_d.mirror_symmetric_field(sim.arrays["X"])
    fw, fq = whole.compute_forces()[match], quarter.compute_forces()
    planes = np.abs(Xq[:, :2]) < 1e-12
    scale = np.abs(fw).max()
    for a in range(3):
        expect = fw[:, a] * 0.5 ** planes.sum(axis=1)
        free = ~planes[:, a] if a < 2 else np.ones(len(Xq), bool)
        assert np.abs(fq[free, a] - expect[free]).max() <= 1e-9 * scale


def test_refusals_name_the_key():
    with pytest.raises(ParamError, match="symmetry"):
        Csg3D(parts=SPHERE_MINUS_OCTANT["parts"], symmetry=("x",))  # not symmetric about x=0
    with pytest.raises(ParamError, match="parts.1.shape"):
        Csg3D(parts=({"shape": "sphere", "radius": R}, {"shape": "disc", "radius": R}))
    with pytest.raises(ParamError, match="parts.0.op"):
        Csg3D(parts=({"shape": "sphere", "radius": R, "op": "difference"},))
    with pytest.raises(ParamError, match="parts.0.velocity"):
        Csg3D(parts=({"shape": "sphere", "radius": R, "velocity": [1, 0, 0]},))
    with pytest.raises(ParamError, match="empty body"):
        Csg3D(parts=({"shape": "sphere", "radius": R},
                     {"shape": "sphere", "radius": 2 * R, "op": "difference"}))
    with pytest.raises(ParamError, match="unbounded|do not bound"):
        Polyhedron(faces=((1, 0, 0, 1e-3), (-1, 0, 0, 0), (0, 1, 0, 1e-3), (0, -1, 0, 0)))
    with pytest.raises(ParamError, match="no interior"):
        Polyhedron(faces=((1, 0, 0, -1e-3), (-1, 0, 0, 0), (0, 1, 0, 1e-3), (0, -1, 0, 0),
                          (0, 0, 1, 1e-3), (0, 0, -1, 0)))
    with pytest.raises(ParamError, match="zero normal"):
        Polyhedron(faces=((0, 0, 0, 1e-3),) * 4)


def test_scene_syntax_from_toml(tmp_path):
    """The body tables as a scene file writes them (no config change: the loader types the
    parts' keys from the part shapes' own parameters)."""
    import tomllib

    text = """
[body]
shape = "csg-3d"
symmetry = ["x", "y"]
velocity = [0.0, 0.0, -10.0]
[[body.parts]]
shape = "sphere"
radius = 2e-3
[[body.parts]]
shape = "cylinder-3d"
op = "difference"
radius = 1e-3
length = 4e-3
z0 = -2e-3
"""
    body = tomllib.loads(text)["body"]
    sim = _sim(body, n=4)
    assert sim.scene.shape.name == "csg-3d"
    assert np.allclose(sim.arrays["v"], [0.0, 0.0, -10.0])
    assert sim.lattice.positions[:, :2].min() >= -1e-12
