"""Foundation: the command line -- bad input, refusals, health stops, output files, determinism
and interruption (issue "Foundation"). Exit status: 0 ok, 1 runtime, 2 bad scene, 130 SIGINT."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import netCDF4
import numpy as np
import pytest
from click.testing import CliRunner

import impactdem
from impactdem.cli import main
from impactdem.config import load_scene, scene_from_dict
from impactdem.io.netcdf import resolved_scene
from impactdem.io.tomlwrite import dumps

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = str(ROOT / "examples" / "elastic_impact.toml")
DATA = Path(__file__).resolve().parent / "data"
SHORT = ["--set", "time.end=3e-6", "--set", "output.interval=0.5e-6"]


def cli(*args, env=None):
    return CliRunner().invoke(main, [str(a) for a in args], env=env)


def _example_dict() -> dict:
    return tomllib.loads(Path(EXAMPLE).read_text())


def _write(tmp_path, data: dict, name="scene.toml") -> Path:
    path = tmp_path / name
    path.write_text(dumps(data))
    return path


def _refused(result, *needles):
    """Exit 2, every needle in stderr, and an orderly message (no traceback, no stray error)."""
    assert result.exit_code == 2, result.output
    assert isinstance(result.exception, SystemExit)
    assert "Traceback" not in result.stderr
    assert result.stderr.startswith("impactdem: error: ")
    for n in needles:
        assert n in result.stderr, result.stderr


def _edit(path: str, value):
    def apply(d):
        *head, last = path.split(".")
        node = d
        for p in head:
            node = node[p]
        if value is KeyError:
            del node[last]
        else:
            node[last] = value
        return d

    return apply


BAD_SCENES = {
    "unknown model name": (_edit("material.model", "elastc"),
                           ["material.model", "unknown material model", "'elastic'"]),
    "misspelt key": (lambda d: (d["material"].update(youngs_modulos=1e9), d)[1],
                     ["material.youngs_modulos", "unknown key", "'youngs_modulus'"]),
    "negative radius": (_edit("body.radius", -1e-3), ["body.radius", "> 0"]),
    "string for a number": (_edit("material.density", "heavy"),
                            ["material.density", "must be a number", "'heavy'"]),
    "missing required key": (_edit("material.poisson_ratio", KeyError),
                             ["material.poisson_ratio", "required key is missing"]),
    "unknown boundary face": (lambda d: (d["boundary"].append(
        {"model": "fixed", "face": "side"}), d)[1], ["boundary.1.face", "'side'", "bottom"]),
}


@pytest.mark.parametrize("case", list(BAD_SCENES))
def test_bad_scene_exits_2_naming_the_key(tmp_path, case):
    edit, needles = BAD_SCENES[case]
    path = _write(tmp_path, edit(_example_dict()))
    _refused(cli("check", path), str(path), *needles)


@pytest.mark.parametrize("override, needles", [
    ("lattice.elements_across", ["lattice.elements_across", "dotted.key=value"]),
    ("lattice.elements_acros=8", ["lattice.elements_acros", "'elements_across'"]),
    ("time.end=soon", ["time.end", "must be a number"]),
    ("boundary.3.position=1.0", ["boundary.3.position", "out of range"]),
    ("lattice.elements_across=2.5", ["lattice.elements_across", "wrong type"]),
])
def test_bad_override_exits_2(override, needles):
    _refused(cli("run", EXAMPLE, "--set", override, "-o", "/nonexistent/x.nc"), *needles)


def test_bad_input_in_a_real_process_has_no_traceback(tmp_path):
    """The same through the installed entry point (no CliRunner exception handling)."""
    path = _write(tmp_path, _edit("material.model", "elastc")(_example_dict()))
    p = subprocess.run([sys.executable, "-m", "impactdem", "check", str(path)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr and "material.model" in p.stderr


def test_missing_scene_file_exits_2(tmp_path):
    _refused(cli("check", tmp_path / "nope.toml"), "cannot read the scene file")


def test_check_refuses_nu_above_quarter_unless_allowed():
    """nu > 1/4 makes k_s = (1 - 4 nu) k_n < 0: refused with the reason, unless allow_unstable."""
    r = cli("check", EXAMPLE, "--set", "material.poisson_ratio=0.3")
    _refused(r, "material.poisson_ratio", "0.3", "1 - 4 nu", "negative", "allow_unstable")
    ok = cli("check", EXAMPLE, "--set", "material.poisson_ratio=0.3",
             "--set", "allow_unstable=true")
    assert ok.exit_code == 0, ok.output
    assert "k_s/k_n: -0.2" in ok.stdout


def test_check_prints_derived_quantities():
    r = cli("check", EXAMPLE)
    assert r.exit_code == 0, r.output
    for needle in ("OK", "elements: 627", "bar wave speed c_0 [m/s]: 3619.66", "dt_crit",
                   "steps (at the initial dt):", "frames: 81"):
        assert needle in r.stdout


def test_explicit_dt_above_dt_crit_is_refused_at_setup(tmp_path):
    """dt = 1 us is ~17 x dt_crit (58.7 ns) of the example: exit 2 before anything runs."""
    out = tmp_path / "never.nc"
    for cmd in ("check", "run"):
        r = cli(cmd, EXAMPLE, "--set", "time.dt=1e-6", *(["-o", out] if cmd == "run" else []))
        _refused(r, "time.dt", "dt_crit")
    assert not out.exists()
    assert cli("check", EXAMPLE, "--set", "time.dt=2e-8").exit_code == 0  # below: accepted


def test_unstable_run_stops_with_exit_1_and_keeps_frames(tmp_path):
    """nu = 0.35 with allow_unstable on a free block: the health check stops the run (exit 1)
    with a message saying why; the frames written before are a readable, finite netCDF."""
    out = tmp_path / "unstable.nc"
    r = cli("run", DATA / "unstable_free_block.toml", "-o", out)
    assert r.exit_code == 1, r.output
    assert isinstance(r.exception, SystemExit) and "Traceback" not in r.stderr
    assert "unstable" in r.stderr and "energy" in r.stderr
    assert "frames kept" in r.stderr
    ds = impactdem.open_run(out)
    assert 1 <= ds.sizes["time"] < 41
    assert np.isfinite(ds["position"].values).all()
    assert ds.attrs["status"].startswith("stopped: ")


@pytest.fixture(scope="module")
def example_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "impact.nc"
    r = cli("run", EXAMPLE, "-o", out, *SHORT, "--set", "output.fields=['position', 'velocity', "
            "'strain', 'force']")
    assert r.exit_code == 0, r.output
    return out, r


def test_output_variables_have_units_and_long_names(example_run):
    out, _ = example_run
    with netCDF4.Dataset(out) as ds:
        assert {"position", "velocity", "strain", "force", "energy_total"} <= set(ds.variables)
        for name, var in ds.variables.items():
            assert var.getncattr("long_name"), name
            if getattr(var, "cf_role", "") == "mesh_topology":
                continue  # the UGRID container variable holds no quantity
            assert "units" in var.ncattrs(), name  # string labels (axis, component): "1"
        assert ds["position"].units == "m" and ds["velocity"].units == "m/s"
        assert ds["energy_kinetic"].units == "J" and ds["time"].units == "s"


def test_output_global_attrs_reproduce_the_scene(example_run, registry):
    """The resolved scene TOML in the file parses and re-validates to the same scene."""
    out, _ = example_run
    ds = impactdem.open_run(out)
    data = tomllib.loads(ds.attrs["scene_toml"])
    again = scene_from_dict(data, registry)
    original = load_scene(EXAMPLE, SHORT[1::2] + ["output.fields=['position', 'velocity', "
                                                  "'strain', 'force']"])
    assert resolved_scene(again) == resolved_scene(original)
    assert again.material == original.material and again.boundary == original.boundary
    import numba

    assert json.loads(ds.attrs["plugins"])["impactdem.models"] == impactdem.__version__
    assert ds.attrs["numba_version"] == numba.__version__
    assert ds.attrs["numpy_version"] == np.__version__
    assert ds.attrs["status"] == "complete"


def test_open_run_dataset_layout(example_run):
    out, r = example_run
    ds = impactdem.open_run(out)
    assert {"time", "element", "link", "axis"} <= set(ds.sizes)
    assert ds.sizes["time"] == 7 and ds.sizes["element"] == 627 and ds.sizes["link"] == 1661
    assert ds["position"].dims == ("time", "element", "axis")
    assert list(ds["axis"].values) == ["r", "z"]
    np.testing.assert_allclose(ds["time"].values, np.linspace(0, 3e-6, 7), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(ds["position"].values[0], ds["reference_position"].values)
    assert "wrote" in r.stdout and "7 frames" in r.stdout


def test_dt_attribute_is_the_step_used(example_run):
    """dt_s is the (initial) step the run takes: below safety_factor x dt_crit and lowered by
    frame_plan so that a frame interval (0.5 us) is a whole number of steps."""
    out, _ = example_run
    ds = impactdem.open_run(out)
    dt = ds.attrs["dt_s"]
    assert dt <= ds.attrs["dt_crit_s"] * 0.5 * (1 + 1e-12)
    steps = 0.5e-6 / dt
    assert steps == pytest.approx(round(steps), abs=1e-6)


def test_runs_are_deterministic(example_run, tmp_path):
    out, _ = example_run
    again = tmp_path / "again.nc"
    r = cli("run", EXAMPLE, "-o", again, *SHORT, "--set", "output.fields=['position', "
            "'velocity', 'strain', 'force']")
    assert r.exit_code == 0
    a, b = impactdem.open_run(out), impactdem.open_run(again)
    assert set(a.data_vars) == set(b.data_vars)
    for name in a.data_vars:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
    assert a.attrs["scene_toml"] == b.attrs["scene_toml"]


def _frames(path) -> int:
    try:
        with netCDF4.Dataset(path) as ds:
            return len(ds.dimensions["time"])
    except (OSError, KeyError, RuntimeError):
        return 0


def test_sigint_keeps_a_readable_file_and_exits_130(tmp_path, monkeypatch):
    """SIGINT after >= 2 frames: exit 130, the frames so far in a readable file."""
    monkeypatch.setenv("HDF5_USE_FILE_LOCKING", "FALSE")  # read while the run writes
    out = tmp_path / "long.nc"
    env = dict(os.environ, HDF5_USE_FILE_LOCKING="FALSE")
    proc = subprocess.Popen(
        [sys.executable, "-m", "impactdem", "run", EXAMPLE, "-o", str(out),
         "--set", "time.end=1e-2", "--set", "output.interval=1e-5"],  # 1000 frames, ~0.1 s each
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        deadline = time.monotonic() + 120
        while _frames(out) < 2:
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "no frames written"
            time.sleep(0.1)
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr
    ds = impactdem.open_run(out)
    n = ds.sizes["time"]
    assert 2 <= n < 1001
    assert ds.attrs["status"] == "interrupted"
    assert np.isfinite(ds["position"].values[:2]).all()
    assert np.all(np.diff(ds["time"].values[:n - 1]) > 0)


def test_bench_command_reports_rates():
    """Smoke test of ``impactdem bench`` on a small lattice (rates are machine-dependent)."""
    r = cli("bench", "--links", "3000", "--repeat", "1")
    assert r.exit_code == 0, r.output
    for needle in ("link-updates/s", "STREAM triad", "GB/s", "B moved per link update",
                   "element-steps/s"):
        assert needle in r.stdout
