"""The run file is self-describing: CF-1.10 / UGRID-1.0 attributes, provenance, the time
coordinate, the mesh topology, per-link outputs, and incomplete frames left out on reading."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import netCDF4
import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

import impactdem
from impactdem.cli import main
from impactdem.config import load_scene
from impactdem.engine import Simulation
from impactdem.io.netcdf import RunWriter, open_run

ROOT = Path(__file__).resolve().parents[1]
ELASTIC = str(ROOT / "examples" / "elastic_impact.toml")
SHORT = ["--set", "time.end=1e-6", "--set", "output.interval=0.5e-6"]


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("cf") / "cf.nc"
    r = CliRunner().invoke(main, ["run", ELASTIC, "-o", str(out), *SHORT])
    assert r.exit_code == 0, r.output
    return out


def test_global_attributes(run_file):
    ds = open_run(run_file)
    a = ds.attrs
    assert a["Conventions"] == "CF-1.10 UGRID-1.0"
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", a["date_created"])
    assert a["history"].startswith(a["date_created"]) and " run " in a["history"]
    assert ELASTIC in a["history"] and "time.end=1e-6" in a["history"]
    assert a["impactdem_version"] == impactdem.__version__
    assert a["source"].startswith(f"impactdem {impactdem.__version__}")
    assert a["impactdem_git_commit"]  # a commit in a checkout, "unknown" in an installed wheel
    assert a["status"] == "complete" and a["frames"] == 3
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", a["date_finished"])


def test_time_is_a_cf_coordinate_decoded_as_float_seconds(run_file):
    with netCDF4.Dataset(run_file) as nc:
        t = nc["time"]
        assert (t.standard_name, t.units, t.axis) == ("time", "s", "T")
        assert nc.dimensions["time"].isunlimited()
    ds = xr.open_dataset(run_file)  # plain xarray, default decoding
    assert ds["time"].dtype == np.float64
    np.testing.assert_allclose(ds["time"].values, [0.0, 0.5e-6, 1e-6], rtol=0, atol=1e-18)
    ds.close()


def test_ugrid_mesh_topology(run_file):
    with netCDF4.Dataset(run_file) as nc:
        mesh = nc["mesh"]
        assert mesh.cf_role == "mesh_topology" and mesh.topology_dimension == 1
        coords = mesh.node_coordinates.split()
        assert coords == ["element_r", "element_z"]
        for c in coords:
            assert nc[c].dimensions == ("element",) and nc[c].units == "m"
        np.testing.assert_array_equal(np.c_[nc["element_r"][:], nc["element_z"][:]],
                                      nc["reference_position"][:])
        edges = nc[mesh.edge_node_connectivity]
        assert edges.cf_role == "edge_node_connectivity" and edges.start_index == 0
        assert edges.dimensions == ("link", "pair")
        assert int(edges[:].min()) == 0 and int(edges[:].max()) == len(nc.dimensions["element"]) - 1
        for name in ("position", "velocity", "strain", "mass"):
            assert (nc[name].mesh, nc[name].location) == ("mesh", "node")


@pytest.mark.skipif(shutil.which("ncdump") is None, reason="ncdump (netcdf-bin) not installed")
def test_ncdump_header_is_self_describing(run_file):
    head = subprocess.run(["ncdump", "-h", str(run_file)], capture_output=True, text=True,
                          check=True).stdout
    for needle in (':Conventions = "CF-1.10 UGRID-1.0"', 'time:standard_name = "time"',
                   'mesh:cf_role = "mesh_topology"', ":history = ", 'status = "complete"'):
        assert needle in head


def test_link_outputs_and_new_energy_buckets_are_written(tmp_path, monkeypatch):
    """A simulation that declares per-link outputs (``link_outputs`` / ``link_output``) gets one
    ("link",) variable each, holding the latest frame's values; the energy variables follow
    whatever buckets ``energies()`` returns."""
    sim = Simulation(load_scene(ELASTIC, SHORT[1::2]))
    n_links = sim.lattice.n_links
    sim.link_outputs = {"link_stretch": ("1", "link length / reference length")}
    calls = []

    def link_output(name):
        calls.append(name)
        return np.full(n_links, float(len(calls)))

    sim.link_output = link_output
    energies = sim.energies

    def more_energies():
        return {**energies(), "friction": 0.25}

    monkeypatch.setattr(sim, "energies", more_energies)
    out = tmp_path / "links.nc"
    w = RunWriter(out, sim)
    w.write_frame(sim, sim.energies())
    w.write_frame(sim, sim.energies())
    w.finish("complete")
    ds = open_run(out)
    assert ds["link_stretch"].dims == ("link",)
    assert ds["link_stretch"].attrs["location"] == "edge"
    np.testing.assert_array_equal(ds["link_stretch"].values, 2.0)  # the second frame's values
    np.testing.assert_array_equal(ds["energy_friction"].values, [0.25, 0.25])


def test_a_frame_cut_short_is_left_out_on_reading(tmp_path):
    """Simulate a writer killed between the fields of a frame and its time: the reader drops
    that frame (its time is NaN, the fill value)."""
    out = tmp_path / "cut.nc"
    r = CliRunner().invoke(main, ["run", ELASTIC, "-o", str(out), *SHORT])
    assert r.exit_code == 0
    with netCDF4.Dataset(out, "a") as nc:
        nc["position"][3] = nc["position"][2]  # a 4th frame whose time never came
    with netCDF4.Dataset(out) as nc:
        assert len(nc.dimensions["time"]) == 4
    ds = open_run(out)
    assert ds.sizes["time"] == 3 and np.isfinite(ds["time"].values).all()
