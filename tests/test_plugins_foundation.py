"""Foundation: third-party plugins (issue "Foundation").

(a) a local plugin file named by a scene (tests/data/damped_links.py: link law damped-elastic);
(b) the separately installed package plugins/impactdem-example-plugin (entry point group
``impactdem``: link law ``central``). Both are written against the public API only.
"""

from __future__ import annotations

import importlib.metadata
import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import impactdem
from impactdem.cli import main
from impactdem.config import load_scene, scene_from_dict
from impactdem.engine import Simulation
from impactdem.plugins import AUTOLOAD_ENV, get_plugins

DATA = Path(__file__).resolve().parent / "data"
DAMPED = DATA / "damped_impact.toml"


def cli(*args, env=None):
    return CliRunner().invoke(main, [str(a) for a in args], env=env)


# -- (a) local plugin file -----------------------------------------------------------------------
def test_local_plugin_file_registers_its_link_law():
    scene = load_scene(DAMPED)
    plugins = get_plugins(scene.plugins)
    entry = plugins.registry.get("link_law", "damped-elastic")
    assert entry.plugin.startswith("local:") and entry.plugin.endswith("damped_links.py")
    assert plugins.versions[entry.plugin] == "local file"
    assert scene.link_law.damping_ratio == 0.1
    # without the file named in the scene the model does not exist
    assert "damped-elastic" not in get_plugins().registry.names("link_law")


def _rebound(scene):
    sim = Simulation(scene)
    summary = sim.run()
    a = sim.arrays
    return sim.energies(), summary, float((a["mass"] * a["v"][:, 1]).sum() / a["mass"].sum())


def test_damped_link_law_dissipates_measurably():
    """Same impact, elastic vs damped links (zeta = 0.1): the damped rod rebounds with less
    kinetic energy, the dashpots' dissipated energy accounts for the difference (total energy
    incl. dissipation conserved within 1 %; the P dt estimate uses the half-step velocity),
    and the elastic run loses nothing (within 0.1 %)."""
    damped = load_scene(DAMPED)
    plugins = get_plugins(damped.plugins)
    raw = dict(damped.raw)
    raw["link_law"] = {"model": "elastic"}
    elastic = scene_from_dict(raw, plugins.registry, base_dir=DAMPED.parent)
    e_el, s_el, v_el = _rebound(elastic)
    e_d, s_d, v_d = _rebound(damped)
    ke0 = e_el["total"]  # = 1/2 M (10 m/s)^2 at t = 0, conserved by the elastic run
    assert abs(s_el["energy_balance_error"]) < 1e-3 and e_el["dissipated"] == 0.0
    assert e_d["dissipated"] > 0.02 * ke0
    assert e_d["kinetic"] < e_el["kinetic"] - 0.02 * ke0
    assert v_d < v_el
    assert abs(s_d["energy_balance_error"]) < 0.01
    assert e_d["total"] == pytest.approx(ke0, rel=0.01)


def test_local_plugin_scene_runs_from_the_cli(tmp_path):
    out = tmp_path / "damped.nc"
    r = cli("run", DAMPED, "-o", out, "--set", "time.end=2e-6")
    assert r.exit_code == 0, r.output
    ds = impactdem.open_run(out)
    versions = json.loads(ds.attrs["plugins"])
    assert any(k.endswith("damped_links.py") and v == "local file" for k, v in versions.items())
    assert 'model = "damped-elastic"' in ds.attrs["scene_toml"]


def test_missing_local_plugin_file_exits_2(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text(DAMPED.read_text().replace("damped_links.py", "no_such_plugin.py"))
    r = cli("check", scene)
    assert r.exit_code == 2 and "plugins" in r.stderr and "no_such_plugin.py" in r.stderr
    assert "Traceback" not in r.stderr


# -- (b) installed entry-point plugin ------------------------------------------------------------
try:
    EXAMPLE_VERSION = importlib.metadata.version("impactdem-example-plugin")
except importlib.metadata.PackageNotFoundError:
    EXAMPLE_VERSION = None
needs_example = pytest.mark.skipif(
    EXAMPLE_VERSION is None, reason="impactdem-example-plugin is not installed "
    "(pip install plugins/impactdem-example-plugin; .ci/run does this)")

# height 9 x 2R (R = width / (10 sqrt 3)): a regular lattice, every link 2R
CENTRAL = {"body": {"shape": "rectangle", "width": 10e-3, "height": 9 * 2e-3 / math.sqrt(3)},
           "lattice": {"elements_across": 10}, "link_law": {"model": "central"},
           "material": {"model": "elastic", "density": 8000.0, "youngs_modulus": 200e9,
                        "poisson_ratio": 0.2},
           "time": {"end": 2e-6}, "initial": {"velocity": [0.0, 0.0]}}


@needs_example
def test_entry_point_plugin_is_listed_with_its_version():
    r = cli("plugins")
    assert r.exit_code == 0
    assert f"example (impactdem-example-plugin {EXAMPLE_VERSION})" in r.stdout
    assert "link_law:central" in r.stdout
    hidden = cli("plugins", env={AUTOLOAD_ENV: "1"})
    assert hidden.exit_code == 0
    assert "impactdem.models" in hidden.stdout and "central" not in hidden.stdout


@needs_example
def test_entry_point_law_gives_a_cauchy_solid(link_virial):
    """Central-force links: the patch test gives nu = 1/4 (Cauchy relation lambda = mu) and the
    material's E, whatever the material's nu (0.2 here). Exact in linear theory; 1e-3 (inside
    the 1 % spec) covers the O(1e-6) geometric nonlinearity."""
    sim = Simulation(scene_from_dict(CENTRAL, get_plugins().registry))
    loop, _ = sim.link_loop()

    def central_forces(x, X, f, links, table):  # the engine-written loop around the body
        loop(x, f, links, table)

    a, lat = sim.arrays, sim.lattice
    inner = np.flatnonzero(np.bincount(a["links"].ravel()) == 6)
    cell = 2.0 * math.sqrt(3.0) * lat.section_radius ** 2 * lat.thickness
    eps = 1e-6
    a["x"][:] = a["X"] * [1.0 + eps, 1.0]
    s = link_virial(central_forces, a["x"], a["X"], a["links"], a["link_law.table"], inner, cell)
    c11, lam = s[0, 0] / eps, s[1, 1] / eps
    a["x"][:] = a["X"] + eps * a["X"][:, ::-1]
    s = link_virial(central_forces, a["x"], a["X"], a["links"], a["link_law.table"], inner, cell)
    mu = s[0, 1] / (2 * eps)
    assert mu == pytest.approx((c11 - lam) / 2, rel=1e-3)  # isotropic
    assert lam / (2 * (lam + mu)) == pytest.approx(0.25, rel=1e-3)
    assert mu * (3 * lam + 2 * mu) / (lam + mu) == pytest.approx(200e9, rel=1e-3)


@needs_example
def test_entry_point_law_runs_and_hides_with_autoload_disabled(tmp_path):
    from impactdem.io.tomlwrite import dumps

    scene = tmp_path / "central.toml"
    data = dict(CENTRAL, boundary=[{"model": "velocity", "face": "bottom",
                                    "velocity": [0.0, 1.0], "ramp_time": 1e-6}])
    scene.write_text(dumps(data))
    out = tmp_path / "central.nc"
    r = cli("run", scene, "-o", out)
    assert r.exit_code == 0, r.output
    ds = impactdem.open_run(out)
    assert ds["velocity"].values[-1, :, 1].max() > 0.5  # the driven block moved
    assert "impactdem-example-plugin" in ds.attrs["plugins"]
    r = cli("check", scene, env={AUTOLOAD_ENV: "1"})
    assert r.exit_code == 2
    assert "link_law.model" in r.stderr and "'central'" in r.stderr


# -- model listing -------------------------------------------------------------------------------
def test_models_show_prints_parameters():
    r = cli("models", "link_law", "--show", "elastic")
    assert r.exit_code == 0
    assert "link_law 'elastic' (plugin impactdem.models)" in r.stdout
    assert "1 - 4 nu" in r.stdout or "nu <= 1/4" in r.stdout
    r = cli("models", "material", "--show", "elastic")
    assert r.exit_code == 0
    for row in ("density [kg/m^3] = '(required)'", "youngs_modulus [Pa]", "poisson_ratio [1]"):
        assert row in r.stdout
    r = cli("models", "boundary", "--show", "rigid-wall")
    assert "side [1] = 'below'" in r.stdout and "one of below, above" in r.stdout
    listing = cli("models", "link-law")
    assert listing.exit_code == 0 and "elastic" in listing.stdout
    assert "hexagonal" not in listing.stdout


@pytest.mark.parametrize("args, needle", [(("models", "linklaw"), "KIND"),
                                          (("models", "link_law", "--show", "elastik"),
                                           "'elastic'")])
def test_models_unknown_kind_or_name_exits_2(args, needle):
    r = cli(*args)
    assert r.exit_code == 2 and needle in r.stderr and "Traceback" not in r.stderr
