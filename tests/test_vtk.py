"""ParaView export (issue 10 item 2): the .vtu frames and the .pvd collection read back with
meshio carry exactly the run file's values (positions, fields, links, per-link data), and the
revolved axisymmetric export is the section rotated about the axis."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import meshio
import numpy as np
import pytest
from click.testing import CliRunner

import impactdem
from impactdem.cli import main
from impactdem.config import load_scene
from impactdem.engine import Simulation
from impactdem.io import RunWriter

ROOT = Path(__file__).resolve().parents[1]
TAYLOR = ROOT / "examples" / "taylor_bar.toml"
PLANE = ROOT / "examples" / "plane_strain_impact.toml"


def _run(scene_path, out, *overrides):
    sim = Simulation(load_scene(scene_path, list(overrides)))
    with RunWriter(out, sim) as w:
        sim.run(writer=w)
    return out


@pytest.fixture(scope="module")
def bar_run(tmp_path_factory):
    """A coarse plastic Taylor bar, 6 us (the impact end is plastic by then), 4 frames."""
    out = tmp_path_factory.mktemp("vtk") / "bar.nc"
    return _run(TAYLOR, out, "lattice.elements_across=4", "time.end=6e-6",
                "output.interval=2e-6")


def _cli(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def _pvd(path):
    root = ET.parse(path).getroot()
    return [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]


def test_section_frames_read_back(bar_run, tmp_path):
    r = _cli("export", bar_run, "--vtk", tmp_path / "out")
    assert r.exit_code == 0, r.output
    ds = impactdem.open_run(bar_run)
    entries = _pvd(tmp_path / "out" / "bar.pvd")
    assert [t for t, _ in entries] == pytest.approx(ds["time"].values.tolist(), abs=0)
    n = ds.sizes["element"]
    links = ds["link_elements"].values
    assert ds["plastic_strain"].values[-1].max() > 0.05  # the export has something to show
    for k, (_, name) in enumerate(entries):
        m = meshio.read(tmp_path / "out" / name)
        x = ds["position"].values[k]
        # axisymmetric section at (r, 0, z): ParaView's z is the axis of symmetry
        np.testing.assert_array_equal(m.points[:, 0], x[:, 0])
        np.testing.assert_array_equal(m.points[:, 1], 0.0)
        np.testing.assert_array_equal(m.points[:, 2], x[:, 1])
        v = ds["velocity"].values[k]
        np.testing.assert_array_equal(m.point_data["velocity"][:, [0, 2]], v)
        # float32 fields pass through unchanged (stored as float64)
        np.testing.assert_array_equal(m.point_data["plastic_strain"],
                                      ds["plastic_strain"].values[k])
        for j, comp in enumerate(ds["component"].values):
            np.testing.assert_array_equal(m.point_data[f"strain_{comp}"],
                                          ds["strain"].values[k, :, j])
        np.testing.assert_array_equal(m.point_data["mass"], ds["mass"].values)
        blocks = {c.type: c.data for c in m.cells}
        np.testing.assert_array_equal(blocks["line"], links)
        np.testing.assert_array_equal(blocks["vertex"].ravel(), np.arange(n))


def test_link_state_as_cell_data(bar_run, tmp_path):
    """Per-link variables (as a failure model writes them: dims ("link",)) become cell data of
    the line cells, and ``link_intact`` follows break_time frame by frame."""
    ds = impactdem.open_run(bar_run)
    m_links = ds.sizes["link"]
    rng = np.random.default_rng(3)
    bt = np.full(m_links, np.nan)
    broken = rng.choice(m_links, size=20, replace=False)
    bt[broken] = rng.uniform(0.5e-6, 5.5e-6, size=20)
    mode = np.where(np.isnan(bt), "intact", "tension").astype(object)
    mode[broken[:7]] = "shear"
    ds["break_time"] = ("link",), bt, {"units": "s"}
    ds["break_mode"] = ("link",), mode
    path = tmp_path / "failed.nc"
    ds.to_netcdf(path)
    from impactdem.io.vtk import export_vtk

    pvd = export_vtk(path, tmp_path / "v")
    for t, name in _pvd(pvd):
        m = meshio.read(pvd.parent / name)
        kinds = [c.type for c in m.cells]
        line = kinds.index("line")
        np.testing.assert_array_equal(m.cell_data["break_time"][line], bt)
        assert np.isnan(m.cell_data["break_time"][kinds.index("vertex")]).all()
        intact = m.cell_data["link_intact"][line]
        np.testing.assert_array_equal(intact, ~(bt <= t))
        codes = m.cell_data["break_mode"][line]  # sorted labels: intact 0, shear 1, tension 2
        np.testing.assert_array_equal(codes[mode == "shear"], 1.0)
        np.testing.assert_array_equal(codes[mode == "intact"], 0.0)
    assert intact.sum() == m_links - 20  # at 6 us every chosen link has broken


def test_revolved_axisymmetric(bar_run, tmp_path):
    nt = 12
    r = _cli("export", bar_run, "--vtk", tmp_path / "rev", "--revolve", nt, "--stride", 2)
    assert r.exit_code == 0, r.output
    ds = impactdem.open_run(bar_run)
    entries = _pvd(tmp_path / "rev" / "bar.pvd")
    assert [e[1] for e in entries] == ["bar_0000.vtu", "bar_0002.vtu", "bar_0003.vtu"]
    m = meshio.read(tmp_path / "rev" / "bar_0003.vtu")
    x, v = ds["position"].values[-1], ds["velocity"].values[-1]
    n = x.shape[0]
    assert m.points.shape == (nt * n, 3)
    theta = m.point_data["theta"]
    rr = np.hypot(m.points[:, 0], m.points[:, 1])
    np.testing.assert_allclose(rr, np.tile(x[:, 0], nt), rtol=1e-12)
    np.testing.assert_array_equal(m.points[:, 2], np.tile(x[:, 1], nt))
    np.testing.assert_allclose(np.arctan2(m.points[:, 1], m.points[:, 0]) % (2 * np.pi),
                               theta, atol=1e-12)
    # the radial velocity points along the rotated radius; the axial one stays on z
    vel = m.point_data["velocity"]
    vr = vel[:, 0] * np.cos(theta) + vel[:, 1] * np.sin(theta)
    np.testing.assert_allclose(vr, np.tile(v[:, 0], nt), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(-vel[:, 0] * np.sin(theta) + vel[:, 1] * np.cos(theta), 0.0,
                               atol=1e-9)
    quads = {c.type: c.data for c in m.cells}["quad"]
    assert quads.shape == (nt * ds.sizes["link"], 4)
    # every quad joins one link at angle k to the same link at angle k+1
    links = ds["link_elements"].values
    first = quads[: ds.sizes["link"]]
    np.testing.assert_array_equal(first[:, :2], links)
    np.testing.assert_array_equal(first[:, 2:], links[:, ::-1] + n)


def test_plane_strain_and_refusals(tmp_path):
    run = _run(PLANE, tmp_path / "ps.nc", "lattice.elements_across=4", "time.end=1e-6",
               "output.frames=2")
    r = _cli("export", run, "--vtk", tmp_path / "ps")
    assert r.exit_code == 0, r.output
    ds = impactdem.open_run(run)
    last = _pvd(tmp_path / "ps" / "ps.pvd")[-1][1]
    m = meshio.read(tmp_path / "ps" / last)
    np.testing.assert_array_equal(m.points[:, :2], ds["position"].values[-1])
    np.testing.assert_array_equal(m.points[:, 2], 0.0)
    r = _cli("export", run, "--vtk", tmp_path / "bad", "--revolve", 8)
    assert r.exit_code == 2 and "only an axisymmetric run" in r.output
    not_run = tmp_path / "x.nc"
    not_run.write_text("no")
    r = _cli("export", not_run, "--vtk", tmp_path / "bad")
    assert r.exit_code == 2 and "not a readable run file" in r.output
