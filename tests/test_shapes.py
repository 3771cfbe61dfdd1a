"""Shapes beyond cylinders and rectangles (issue 7): discs, polygons with holes (plane strain and
axisymmetric), csg unions/differences; the hexagonal lattice that keeps the centres inside;
cell volumes against exact areas / revolved volumes; bad input naming the key."""

from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest

from impactdem.config import scene_from_dict
from impactdem.errors import SceneError
from impactdem.models.lattices.hexagonal import Hexagonal
from impactdem.models.shapes import Csg, Cylinder, Disc, Polygon, Rectangle


def circle(c, r, n=48):
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return [[c[0] + r * math.cos(a), c[1] + r * math.sin(a)] for a in t]


def _digest(lat) -> str:
    h = hashlib.sha256()
    for a in (lat.positions, lat.volume, lat.cell_area, lat.links, lat.surface_offset):
        h.update(np.ascontiguousarray(a).tobytes())
    for k in sorted(lat.faces):
        if k != "boundary":
            h.update(k.encode())
            h.update(np.asarray(lat.faces[k], dtype=np.int64).tobytes())
    return h.hexdigest()[:16]


def test_box_lattices_unchanged_bit_for_bit():
    """Digests of positions, volumes, cell areas, links, offsets and faces recorded with the
    lattice code before general shapes existed (commit 4a7f3ec)."""
    want = ["dc82135aa73f2ed1", "d8e550fd1042f2c4", "2c555397e447ba39",
            "2c665b2de8c17d23", "4aaae6a2960354ed", "1540c16d9bc683ef"]
    got = []
    for shape in (Cylinder(radius=2e-3, length=7e-3),
                  Rectangle(width=10e-3, height=13e-3, x0=-1e-3, y0=2e-3, thickness=0.3)):
        for kw in ({"elements_across": 6}, {"elements_across": 11, "fit_length": True},
                   {"section_radius": 3e-4, "perturbation": 0.1, "seed": 3}):
            got.append(_digest(Hexagonal(**kw).build(shape)))
    assert got == want


def test_polygon_rectangle_gives_the_rectangle_lattice():
    """A polygon that is a rectangle of whole 2R steps keeps every element of the box lattice,
    so it reproduces the rectangle's lattice (the centre rule and the on-boundary halving agree
    with the box lattice's half cells)."""
    w, n = 2.0**-7, 10  # x0 + w - x0 == w exactly, so the polygon's box is the rectangle
    R = w / (n * math.sqrt(3))
    h = 2 * R * 13
    rect = Rectangle(width=w, height=h, x0=2.0**-8, y0=0.0, thickness=0.2)
    poly = Polygon(vertices=[[2.0**-8, 0.0], [2.0**-8 + w, 0.0], [2.0**-8 + w, h],
                             [2.0**-8, h]], thickness=0.2)
    a, b = Hexagonal(elements_across=n).build(rect), Hexagonal(elements_across=n).build(poly)
    assert _digest(a) == _digest(b)
    np.testing.assert_array_equal(a.faces["boundary"], b.faces["boundary"])


def _perimeter_measure(rings, axisym):
    """Boundary length (plane) or integral of r ds (revolved) of the rings."""
    total = 0.0
    for ring in rings:
        r = np.asarray(ring, dtype=float)
        a, b = r, np.roll(r, -1, axis=0)
        ds = np.linalg.norm(b - a, axis=1)
        total += float(np.sum(ds * (0.5 * (a[:, 0] + b[:, 0]) if axisym else 1.0)))
    return total


L_SECTION = [[0, 0], [6e-3, 0], [6e-3, 2e-3], [2e-3, 2e-3], [2e-3, 9e-3], [0, 9e-3]]
TUBE = [[1e-3, 0], [7e-3, 0], [3e-3, 8e-3]]
TUBE_HOLE = [[2.5e-3, 1e-3], [5e-3, 1e-3], [3e-3, 4e-3]]
PLATE = [[0, 0], [20e-3, 0], [20e-3, 40e-3], [0, 40e-3]]

CASES = {
    # name: (shape, exact volume [m^3], boundary measure (length or integral r ds))
    "disc": (Disc(radius=5e-3, center=(1e-3, 2e-3), thickness=0.01),
             math.pi * 25e-6 * 0.01, 2 * math.pi * 5e-3),
    "plate with hole": (Polygon(vertices=PLATE, holes=[circle((10e-3, 20e-3), 4e-3)]),
                        None, _perimeter_measure([PLATE, circle((10e-3, 20e-3), 4e-3)], False)),
    "axisymmetric L": (Polygon(space="axisymmetric", vertices=L_SECTION),
                       2 * math.pi * ((6e-3) ** 2 / 2 * 2e-3 + (2e-3) ** 2 / 2 * 7e-3),
                       _perimeter_measure([L_SECTION], True)),
    "axisymmetric ring with cavity": (
        Polygon(space="axisymmetric", vertices=TUBE, holes=[TUBE_HOLE]), None,
        _perimeter_measure([TUBE, TUBE_HOLE], True)),
    "csg plate minus disc": (
        Csg(parts=[{"shape": "rectangle", "width": 30e-3, "height": 20e-3},
                   {"shape": "disc", "op": "difference", "center": [15e-3, 10e-3],
                    "radius": 5e-3}], thickness=0.5),
        (600e-6 - math.pi * 25e-6) * 0.5, 100e-3 + 2 * math.pi * 5e-3),
    "csg sphere (axisymmetric)": (
        Csg(parts=[{"shape": "disc", "center": [0.0, 3e-3], "radius": 3e-3}],
            space="axisymmetric"),
        4 / 3 * math.pi * 27e-9, 4 * 9e-6),  # integral of r ds over the half circle = 2 r^2
}


@pytest.mark.parametrize("name", list(CASES))
def test_cell_volumes_sum_to_the_shape_volume(name):
    """Tolerance: the centre rule puts each boundary cell wholly in or out, an error of at most
    about half a cell depth (R) per unit boundary length; measured errors are 0.1-0.25 of
    measure x R / A, so |error| <= 0.5 measure x R / A, at three resolutions (the bound halves
    with each doubling)."""
    shape, exact, measure = CASES[name]
    if exact is None:
        exact = shape.volume
    axisym = shape.space == "axisymmetric"
    area_like = exact / (2 * math.pi) if axisym else exact / shape.thickness
    errs = []
    for n in (16, 32, 64):
        lat = Hexagonal(elements_across=n, fit_length=True).build(shape)
        err = abs(lat.volume.sum() / exact - 1.0)
        tol = 0.5 * measure * lat.section_radius / area_like
        assert err <= tol, (n, err, tol)
        errs.append(err)
    assert errs[-1] < 0.02


def test_polygon_volume_formulas():
    p = Polygon(vertices=PLATE, holes=[[[5e-3, 5e-3], [5e-3, 10e-3], [10e-3, 10e-3],
                                        [10e-3, 5e-3]]], thickness=2.0)
    assert math.isclose(p.area, 800e-6 - 25e-6, rel_tol=1e-12)
    assert math.isclose(p.volume, 2.0 * p.area, rel_tol=1e-12)
    # revolved: a rectangle [1, 3] x [0, 2] -> pi (3^2 - 1^2) 2, either orientation
    for verts in ([[1, 0], [3, 0], [3, 2], [1, 2]], [[1, 0], [1, 2], [3, 2], [3, 0]]):
        assert math.isclose(Polygon(vertices=verts, space="axisymmetric").volume,
                            math.pi * 8 * 2, rel_tol=1e-12)


def test_no_element_in_the_hole():
    hole_c, hole_r = np.array([10e-3, 20e-3]), 4e-3
    shape = Polygon(vertices=PLATE, holes=[circle(hole_c, hole_r, 64)])
    lat = Hexagonal(elements_across=32).build(shape)
    d = np.linalg.norm(lat.positions - hole_c, axis=1)
    inscribed = hole_r * math.cos(math.pi / 64)
    assert d.min() >= inscribed - 1e-9 * lat.section_radius
    # no link crosses the hole (hole diameter >> link length 2R)
    mid = 0.5 * (lat.positions[lat.links[:, 0]] + lat.positions[lat.links[:, 1]])
    assert np.linalg.norm(mid - hole_c, axis=1).min() > 0.9 * inscribed
    # every element is linked only to kept elements, links have length 2R
    L = np.linalg.norm(lat.positions[lat.links[:, 1]] - lat.positions[lat.links[:, 0]], axis=1)
    np.testing.assert_allclose(L, 2 * lat.section_radius, rtol=1e-12)
    # the boundary face rings the hole: elements within 2R of the hole in every 30 deg sector
    count = np.bincount(lat.links.ravel(), minlength=lat.n_elements)
    np.testing.assert_array_equal(lat.faces["boundary"], np.flatnonzero(count < 6))
    near = lat.faces["boundary"][d[lat.faces["boundary"]] < hole_r + 2 * lat.section_radius]
    ang = np.arctan2(*(lat.positions[near] - hole_c).T[::-1])
    assert np.unique(np.floor((ang + np.pi) / (np.pi / 6))).size == 12


def test_faces_of_general_shapes():
    lat = Hexagonal(elements_across=20).build(Disc(radius=1e-3))
    assert set(lat.faces) == {"bottom", "top", "left", "right", "boundary"}
    x = lat.positions
    assert x[lat.faces["bottom"], 1].max() < 0 < x[lat.faces["top"], 1].min()
    axi = Hexagonal(elements_across=20).build(Polygon(space="axisymmetric", vertices=TUBE))
    assert "inner" in axi.faces and "axis" not in axi.faces
    axi = Hexagonal(elements_across=20).build(Polygon(space="axisymmetric",
                                                      vertices=L_SECTION))
    assert "axis" in axi.faces
    cyl = Hexagonal(elements_across=6).build(Cylinder(radius=1e-3, length=2e-3))
    assert set(cyl.faces) == {"bottom", "top", "axis", "outer", "boundary"}


def test_contains_and_boundary():
    d = Disc(radius=1.0, center=(1.0, 0.0))
    np.testing.assert_array_equal(d.contains(np.array([[1.0, 0.0], [2.0, 0.0], [2.1, 0.0]])),
                                  [True, True, False])
    p = Polygon(vertices=[[0, 0], [4, 0], [4, 4], [0, 4]],
                holes=[[[1, 1], [3, 1], [3, 3], [1, 3]]])
    pts = np.array([[0.5, 0.5], [2.0, 2.0], [1.0, 2.0], [5.0, 1.0], [4.0, 4.0]])
    np.testing.assert_array_equal(p.contains(pts), [True, False, True, False, True])
    np.testing.assert_allclose(p.signed_distance(pts), [-0.5, 1.0, 0.0, 1.0, 0.0], atol=1e-15)
    c = Csg(parts=[{"shape": "rectangle", "width": 4.0, "height": 4.0},
                   {"shape": "disc", "op": "difference", "center": [2.0, 2.0], "radius": 1.0},
                   {"shape": "rectangle", "op": "union", "x0": 4.0, "width": 1.0,
                    "height": 1.0},
                   {"shape": "rectangle", "op": "intersection", "x0": -1.0, "y0": -1.0,
                    "width": 10.0, "height": 4.5}])
    pts = np.array([[0.5, 0.5], [2.0, 2.0], [3.0, 2.0], [4.5, 0.5], [4.5, 2.0], [0.5, 3.4],
                    [0.5, 3.9]])
    np.testing.assert_array_equal(c.contains(pts),
                                  [True, False, True, True, False, True, False])
    assert c.extent == (5.0, 4.0) and c.origin == (0.0, 0.0)
    hash(c)  # frozen models stay hashable with table parts


def _body_error(registry, body, needles):
    data = {"body": body, "material": {"model": "elastic", "density": 8000.0,
                                       "youngs_modulus": 200e9, "poisson_ratio": 0.3},
            "time": {"end": 1e-6}}
    with pytest.raises(SceneError) as e:
        scene_from_dict(data, registry, source="s.toml")
    msg = str(e.value)
    for n in needles:
        assert n in msg, msg
    return msg


BAD_BODIES = {
    "self-intersecting": ({"shape": "polygon", "vertices": [[0, 0], [1, 1], [1, 0], [0, 1]]},
                          ["body.vertices", "intersects itself"]),
    "two vertices": ({"shape": "polygon", "vertices": [[0, 0], [1, 1]]},
                     ["body.vertices", "at least 3"]),
    "not numbers": ({"shape": "polygon", "vertices": [[0, 0], [1, "a"], [1, 0]]},
                    ["body.vertices[1][1]", "number"]),
    "r < 0": ({"shape": "polygon", "space": "axisymmetric",
               "vertices": [[-1e-3, 0], [1e-3, 0], [1e-3, 1e-3]]},
              ["body.vertices", "r >= 0", "vertex 0"]),
    "hole outside": ({"shape": "polygon", "vertices": [[0, 0], [1, 0], [1, 1], [0, 1]],
                      "holes": [[[2, 2], [3, 2], [3, 3]]]},
                     ["body.holes.0", "outside"]),
    "hole crossing": ({"shape": "polygon", "vertices": [[0, 0], [1, 0], [1, 1], [0, 1]],
                       "holes": [[[0.5, 0.5], [1.5, 0.5], [0.5, 0.8]]]},
                      ["body.holes.0", "crosses"]),
    "holes overlap": ({"shape": "polygon", "vertices": [[0, 0], [4, 0], [4, 4], [0, 4]],
                       "holes": [[[1, 1], [3, 1], [2, 3]], [[1.5, 1.2], [2.5, 1.2], [2, 2]]]},
                      ["body.holes.1", "overlaps hole 0"]),
    "bad space": ({"shape": "polygon", "space": "3d", "vertices": [[0, 0], [1, 0], [0, 1]]},
                  ["body.space", "plane-strain", "axisymmetric"]),
    "disc radius": ({"shape": "disc", "radius": -1.0}, ["body.radius", "> 0"]),
    "part vertices": ({"shape": "csg", "parts": [
        {"shape": "rectangle", "width": 1.0, "height": 1.0},
        {"shape": "polygon", "op": "difference", "vertices": [[0, 0], [1, 1]]}]},
        ["body.parts.1.vertices", "at least 3"]),
    "part shape": ({"shape": "csg", "parts": [{"shape": "cylindr", "radius": 1.0}]},
                   ["body.parts.0.shape", "rectangle", "disc", "polygon"]),
    "part op": ({"shape": "csg", "parts": [
        {"shape": "disc", "radius": 1.0}, {"shape": "disc", "op": "minus", "radius": 0.5}]},
        ["body.parts.1.op", "difference"]),
    "first op": ({"shape": "csg", "parts": [{"shape": "disc", "op": "difference",
                                             "radius": 1.0}]},
                 ["body.parts.0.op", "must be a union"]),
    "part key": ({"shape": "csg", "parts": [{"shape": "disc", "radiuss": 1.0}]},
                 ["body.parts.0.radiuss", "unknown key", "radius"]),
    "part missing key": ({"shape": "csg", "parts": [{"shape": "disc"}]},
                         ["body.parts.0.radius", "required"]),
    "part thickness": ({"shape": "csg", "parts": [{"shape": "disc", "radius": 1.0,
                                                   "thickness": 2.0}]},
                       ["body.parts.0.thickness", "key of the body"]),
    "empty parts": ({"shape": "csg", "parts": []}, ["body.parts", "non-empty"]),
    "empty result": ({"shape": "csg", "parts": [
        {"shape": "disc", "radius": 1.0},
        {"shape": "rectangle", "op": "difference", "x0": -2.0, "y0": -2.0, "width": 4.0,
         "height": 4.0}]}, ["body.parts", "empty body"]),
}


@pytest.mark.parametrize("case", list(BAD_BODIES))
def test_bad_shapes_name_the_key(registry, case):
    body, needles = BAD_BODIES[case]
    _body_error(registry, body, needles)


def test_lattice_too_coarse_for_the_shape():
    with pytest.raises(SceneError, match="no element centre"):
        Hexagonal(section_radius=1.0).build(Polygon(vertices=[[0, 0], [1e-3, 0], [0, 1e-3]]))


def test_plate_with_hole_example_checks_and_runs(tmp_path):
    """examples/plate_with_hole.toml as is (shortened to 2 us): check, run, one fragment, and
    the lattice mass within 0.5 % of rho x (plate - 24-gon hole) x thickness (measured +0.27 %
    at R = 0.72 mm, of the order of perimeter x R / area x 0.1)."""
    from pathlib import Path

    from click.testing import CliRunner

    from impactdem import fragments, load_scene, open_run
    from impactdem.cli import main

    example = Path(__file__).resolve().parents[1] / "examples" / "plate_with_hole.toml"
    r = CliRunner().invoke(main, ["check", str(example)])
    assert r.exit_code == 0, r.output
    out = tmp_path / "pwh.nc"
    r = CliRunner().invoke(main, ["run", str(example), "-o", str(out), "--set",
                                  "time.end=2e-6", "--set", "output.frames=2"])
    assert r.exit_code == 0, r.output
    ds = open_run(out)
    assert fragments(ds).sizes["fragment"] == 1
    shape = load_scene(example).shape
    exact = 7850.0 * shape.area * shape.thickness
    assert abs(float(ds.mass.sum()) / exact - 1) < 5e-3
    centre = np.array([10e-3, 20e-3])
    assert np.linalg.norm(ds.reference_position.values - centre, axis=1).min() > 3.9e-3


def volume_table(resolutions=(16, 32, 64, 128)):
    """Print the cell-volume error table of docs/validation.md (not a test):
    python -c "import sys; sys.path.insert(0, 'tests'); import test_shapes as t; t.volume_table()"
    """
    print("| shape | " + " | ".join(f"{n} across: error (bound)" for n in resolutions) + " |")
    print("|---|" + "---|" * len(resolutions))
    for name, (shape, exact, measure) in CASES.items():
        exact = shape.volume if exact is None else exact
        area_like = exact / (2 * math.pi) if shape.space == "axisymmetric" else \
            exact / shape.thickness
        cells = []
        for n in resolutions:
            lat = Hexagonal(elements_across=n, fit_length=True).build(shape)
            err = lat.volume.sum() / exact - 1.0
            bound = 0.5 * measure * lat.section_radius / area_like
            cells.append(f"{100 * err:+.3f} % ({100 * bound:.2f} %)")
        print(f"| {name} | " + " | ".join(cells) + " |")


@pytest.mark.parametrize("body,across,wall_axis", [
    ({"shape": "csg", "space": "axisymmetric",
      "parts": [{"shape": "disc", "center": [0.0, 3e-3], "radius": 3e-3}]}, 12, "z"),
    ({"shape": "disc", "radius": 3e-3, "center": [0.0, 3e-3]}, 20, "y"),
])
def test_general_shapes_run_through_the_engine(body, across, wall_axis):
    """An elastic sphere (axisymmetric csg) and a disc (plane strain) hit a rigid wall at 50 m/s
    and bounce. Energy balance within 1 % (the health-check limit used by the other scenes;
    measured < 0.04 %); after 6 us they move away at more than 0.85 of the impact speed
    (measured 0.98 and 0.96; the rest stays in vibration)."""
    from impactdem.analysis.scenes import make

    mat = {"model": "elastic", "density": 7850.0, "youngs_modulus": 210e9, "poisson_ratio": 0.3}
    sim = make({"body": body, "lattice": {"elements_across": across}, "material": mat,
                "initial": {"velocity": [0.0, -50.0]},
                "boundary": [{"model": "rigid-wall", "axis": wall_axis, "position": 0.0}],
                "time": {"end": 6e-6}})
    s = sim.run()
    assert abs(s["energy_balance_error"]) < 0.01
    m, v = sim.arrays["mass"], sim.arrays["v"][:, 1]
    assert (m * v).sum() / m.sum() > 0.85 * 50.0


def test_csg_scene_runs_and_writes(tmp_path):
    from click.testing import CliRunner

    from impactdem.cli import main
    path = tmp_path / "csg.toml"
    path.write_text("""
[body]
shape = "csg"
[[body.parts]]
shape = "rectangle"
width = 10e-3
height = 20e-3
[[body.parts]]
shape = "disc"
op = "difference"
center = [5e-3, 10e-3]
radius = 2.5e-3
[lattice]
elements_across = 8
[material]
model = "elastic"
density = 7850.0
youngs_modulus = 210e9
poisson_ratio = 0.3
[time]
end = 1e-6
[output]
frames = 1
""")
    assert CliRunner().invoke(main, ["check", str(path)]).exit_code == 0
    r = CliRunner().invoke(main, ["run", str(path), "-o", str(tmp_path / "csg.nc")])
    if r.exception is not None and not isinstance(r.exception, SystemExit):
        raise r.exception
    assert r.exit_code == 0, r.output
