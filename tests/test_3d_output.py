"""3D runs end to end through the command line (issue 13): `impactdem run` of a 3D scene file
(FCC box, mls-stress-3d, rigid wall), the netCDF run file (3 axis components, 6 strain
components) and the ParaView export with the 3D positions as they are."""

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from impactdem.cli import main
from impactdem.io.netcdf import open_run
from impactdem.models.strain.measures3d import strain3_from_F

SCENE = Path(__file__).parent / "data" / "box3d_wall.toml"


def test_run_and_export_a_3d_scene(tmp_path):
    out = tmp_path / "box.nc"
    r = CliRunner().invoke(main, ["run", str(SCENE), "--output", str(out)])
    assert r.exit_code == 0, r.output
    ds = open_run(out)
    assert ds.sizes["axis"] == 3 and list(ds["axis"].values) == ["x", "y", "z"]
    assert ds.attrs["space"] == "3d"
    assert list(ds["component"].values) == ["xx", "yy", "zz", "xy", "yz", "xz"]
    x = ds["position"].values
    assert x.shape[2] == 3
    # the body moves down at 5 m/s onto the wall at z = 0: its mean z falls at every frame, the
    # wall holds its bottom layer within a tenth of the grid step h = 1/3 mm, and the energy
    # stays within 1 % (penalty contact at safety 0.3, 40 steps; measured 0.31 %)
    e = ds["energy_total"].values
    assert abs(e[-1] / e[0] - 1.0) < 0.01
    assert np.all(np.diff(x[:, :, 2].mean(axis=1)) < 0)
    assert x[:, :, 2].min() > -0.1e-3 / 3
    # the strain written is the recovered F's small strain (6 components, float32 file)
    eps = ds["strain"].values[0]
    assert np.abs(eps).max() < 1e-12
    vtk = tmp_path / "vtk"
    r = CliRunner().invoke(main, ["export", str(out), "--vtk", str(vtk)])
    assert r.exit_code == 0, r.output
    import meshio

    last = sorted(vtk.glob("*.vtu"))[-1]
    mesh = meshio.read(last)
    assert np.allclose(mesh.points, x[-1])
    assert {"strain_xx", "strain_yz", "velocity"} <= set(mesh.point_data)


def test_strain_measures_of_a_3d_F():
    rng = np.random.default_rng(0)
    G = rng.standard_normal((5, 3, 3)) * 1e-2
    F = np.eye(3) + G
    small = strain3_from_F(F, "small")
    assert np.allclose(small[:, 0], G[:, 0, 0]) and np.allclose(small[:, 4],
                                                                0.5 * (G[:, 1, 2] + G[:, 2, 1]))
    # rotation: Green-Lagrange and Hencky vanish for F = Q
    t = 0.7
    Q = np.array([[np.cos(t), -np.sin(t), 0], [np.sin(t), np.cos(t), 0], [0, 0, 1.0]])
    for m in ("green-lagrange", "hencky"):
        assert np.abs(strain3_from_F(Q[None], m)).max() < 1e-14
    # Hencky of a stretch is the log of the stretches
    h = strain3_from_F(np.diag([1.2, 0.9, 1.0])[None], "hencky")[0]
    assert np.allclose(h[:3], np.log([1.2, 0.9, 1.0]))


def test_quarter_bar_example_checks(tmp_path):
    """The shipped 3D Taylor scene validates and sets up (`impactdem check`)."""
    example = Path(__file__).resolve().parents[1] / "examples" / "quarter_bar_3d.toml"
    r = CliRunner().invoke(main, ["check", str(example)])
    assert r.exit_code == 0, r.output
    assert "mls-stress-3d" in r.output
    # the quarter's extent is the body's (radius, radius, length), faces included: 4 digits
    body = tomllib.loads(example.read_text())["body"]
    line = next(x for x in r.output.splitlines() if "modelled extent (x, y, z)" in x)
    got = [float(v) for v in line.split(":")[1].split("/")]
    want = [body["radius"], body["radius"], body["length"]]
    assert np.allclose(got, want, rtol=5e-4), (got, want)


def test_compression_ratio3_sees_compression_along_z():
    """The 2D measure misses a z compression of a 3D lattice; compression_ratio3 does not
    (links and F alike), and a rigid rotation leaves it at 1."""
    from impactdem.analysis import scenes, three_d
    from impactdem.engine.compression3d import compression_ratio3
    from impactdem.engine.timestep import compression_ratio

    sim = scenes.make(three_d.box_scene("mls-stress-3d", 0.3, (1, 1, 1), 4))
    a, lat = sim.arrays, sim.lattice
    L0 = np.linalg.norm(a["X"][lat.links[:, 1]] - a["X"][lat.links[:, 0]], axis=1)
    intact = np.ones(lat.n_links, dtype=np.uint8)
    free = np.zeros(lat.n_elements, dtype=np.uint8)
    s2_ref = compression_ratio(a["x"], a["links"], intact, L0, a["F"], True, free)
    a["x"][:] = a["X"] * np.array([1.0, 1.0, 0.8])
    sim.compute_forces()
    s3 = compression_ratio3(a["x"], a["links"], intact, L0, a["F"], True, free)
    s2 = compression_ratio(a["x"], a["links"], intact, L0, a["F"], True, free)
    # F's smallest singular value 0.8 (the shortest link is |(h, 0, 0.8 h)| / (sqrt 2 h) = 0.91)
    assert s3 == pytest.approx(0.8, rel=1e-12)
    assert s2 == s2_ref  # the 2D measure does not see a z compression at all
    t = 0.9
    Q = np.array([[1, 0, 0], [0, math.cos(t), -math.sin(t)], [0, math.sin(t), math.cos(t)]])
    a["x"][:] = a["X"] @ Q.T
    sim.compute_forces()
    assert compression_ratio3(a["x"], a["links"], intact, L0, a["F"], True, free) == \
        pytest.approx(1.0, rel=1e-12)
