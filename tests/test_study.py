"""Studies on dask.distributed (issue 10 items 4 and 5): a 4-point study on a local cluster (2
workers, 1 thread each, tiny Taylor bars of 10 us), failures isolated per point, the gathered
Dataset indexed by the study parameters, each point's run file kept; convergence tables against
the finest run, Richardson extrapolation and the reference FE; study-file refusals."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

import impactdem
from impactdem.cli import main
from impactdem.errors import SceneError
from impactdem.study import Cluster, load_study, run_points, run_study
from impactdem.study.convergence import richardson

ROOT = Path(__file__).resolve().parents[1]
TAYLOR = ROOT / "examples" / "taylor_bar.toml"
TINY = {"time.end": 10e-6, "output.interval": 5e-6}


def _study(tmp_path, body: str, name="s.toml") -> Path:
    path = tmp_path / name
    fixed = "\n".join(f'"{k}" = {v!r}' for k, v in TINY.items())
    path.write_text(f'scene = "{TAYLOR}"\n{body}\n[set]\n{fixed}\n')
    return path


def _cli(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.fixture(scope="module")
def client():
    with Cluster(workers=2, threads_per_worker=1) as c:
        yield c


def test_four_point_grid_on_local_cluster(tmp_path):
    """2 x 2 grid (yield stress x resolution) through the command line and its own local
    cluster: one Dataset indexed by both keys, values equal to each kept run file's summary,
    and the physics of the sweep (a stronger bar stays longer at 10 us)."""
    path = _study(tmp_path, '[grid]\n"material.yield_stress" = [300e6, 500e6]\n'
                  '"lattice.elements_across" = [3, 4]\n'
                  '[cluster]\nworkers = 2\nthreads_per_worker = 1\n')
    r = _cli("study", path, "-o", tmp_path / "out", "--no-progress")
    assert r.exit_code == 0, r.output
    assert "4 of 4 points ok" in r.output
    ds = xr.load_dataset(tmp_path / "out" / "study.nc")
    assert ds["length_m"].dims == ("material.yield_stress", "lattice.elements_across")
    assert ds["material.yield_stress"].values.tolist() == [300e6, 500e6]
    assert ds["lattice.elements_across"].values.tolist() == [3, 4]
    for Y in (300e6, 500e6):
        for K in (3, 4):
            pt = ds.sel({"material.yield_stress": Y, "lattice.elements_across": K})
            assert str(pt["status"].values) == "ok"
            run = impactdem.open_run(str(pt["run_file"].values))
            assert run.attrs["status"] == "complete"
            assert float(pt["length_m"]) == run.attrs["summary_length_m"]
            assert int(pt["steps"]) == run.attrs["summary_steps"]
            assert int(pt["elements"]) == run.sizes["element"]
            assert float(run["time"][-1]) == pytest.approx(10e-6, rel=1e-12)
            # the point's own overrides reached the engine
            assert f"material.yield_stress={Y!r}" in run.attrs["study_overrides"]
    # the weaker bar has mushroomed more by 10 us (R0 = 3.2 mm): physics, not bookkeeping;
    # the difference is 0.2-0.35 mm at either resolution, against 0.05-0.2 mm between K = 3, 4
    R = ds["max_radius_surface_m"]
    assert (R.sel({"material.yield_stress": 300e6})
            > R.sel({"material.yield_stress": 500e6}) + 0.1e-3).all()
    assert (ds["length_m"] < 32.4e-3).all()


def test_failures_are_isolated_and_reported(tmp_path, client):
    """A refused point (negative yield stress), a point stopped by a health check and a good
    point in one study: the good point's numbers are there, each failure has its message."""
    path = _study(tmp_path, '[grid]\n"material.yield_stress" = [400e6, -1.0]\n'
                  '"health.energy_growth" = [0.5, 1e-9]\n'
                  '"lattice.elements_across" = [3]\n')
    spec = load_study(path, out_dir=tmp_path / "out")
    ds = run_study(spec, client, progress=False, echo=lambda s: None)
    st = ds["status"].squeeze("lattice.elements_across")
    assert str(st.sel({"material.yield_stress": 400e6, "health.energy_growth": 0.5}).values) \
        == "ok"
    bad = st.sel({"material.yield_stress": -1.0})
    assert (bad == "failed (refused)").all()
    err = ds["error"].squeeze("lattice.elements_across")
    assert "material.yield_stress" in str(err.sel({"material.yield_stress": -1.0,
                                                   "health.energy_growth": 0.5}).values)
    stopped = st.sel({"material.yield_stress": 400e6, "health.energy_growth": 1e-9})
    assert str(stopped.values) == "failed (stopped)"
    assert "energy" in str(err.sel({"material.yield_stress": 400e6,
                                    "health.energy_growth": 1e-9}).values)
    assert ds.attrs["failed_points"] == 3
    ok = ds["length_m"].squeeze("lattice.elements_across")
    assert np.isfinite(ok.sel({"material.yield_stress": 400e6, "health.energy_growth": 0.5}))
    assert np.isnan(ok.sel({"material.yield_stress": -1.0})).all()


def _die_on_bad(scene, overrides, run_file):
    """A point function whose worker process dies for one point (as a segfault would)."""
    import os

    from impactdem.study import run_point

    if "lattice.elements_across=4" in overrides:
        os._exit(3)
    return run_point(scene, overrides, run_file)


def test_lost_worker_is_a_failed_point(tmp_path):
    """A worker that dies under a point is that point's failure only (no retries here, so the
    test stays short; by default dask retries a point on another worker 3 times)."""
    import dask

    tasks = [(str(TAYLOR), ["lattice.elements_across=" + k, "time.end=2e-6"],
              str(tmp_path / f"{k}.nc")) for k in ("3", "4")]
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), \
            Cluster(workers=2, threads_per_worker=1) as c:
        res = run_points(c, tasks, ["K3", "K4"], progress=False, echo=lambda s: None,
                         function=_die_on_bad)
    assert res[0]["status"] == "ok" and res[0]["elements"] > 0
    assert res[1]["status"] == "failed (worker lost)"
    assert "KilledWorker" in res[1]["error"] or "died" in res[1]["error"]


def test_convergence_finest_and_richardson(tmp_path):
    path = _study(tmp_path, 'kind = "convergence"\nresolutions = [3, 4, 6]\n'
                  '[convergence]\nreference = "finest"\nobservables = ["length_m"]\n'
                  '[cluster]\nworkers = 2\n')
    r = _cli("study", path, "-o", tmp_path / "c", "--no-progress")
    assert r.exit_code == 0, r.output
    ds = xr.load_dataset(tmp_path / "c" / "study.nc")
    err = ds["length_m_error"].values
    assert err[-1] == 0.0 and np.all(np.abs(err[:-1]) > 0)
    assert float(ds["length_m_reference"]) == float(ds["length_m"][-1])
    text = (tmp_path / "c" / "convergence.md").read_text()
    assert text.startswith("| lattice.elements_across | elements | steps | wall (s) |")
    assert len([ln for ln in text.splitlines() if ln.startswith("| ")]) == 4  # head + 3 rows
    assert (tmp_path / "c" / "convergence.png").stat().st_size > 10_000
    assert len(list((tmp_path / "c" / "runs").glob("point_*.nc"))) == 3


def test_richardson_recovers_a_known_limit():
    """f(h) = 2 + 0.3 h^1.5 on h = 1/4, 1/6, 1/9: the limit and the order come back exactly
    (to the bisection's 1e-12); oscillating data are refused (NaN)."""
    K = np.array([4.0, 6.0, 9.0])
    f = 2.0 + 0.3 * (1 / K) ** 1.5
    f0, p = richardson(1 / K, f, None)
    assert f0 == pytest.approx(2.0, abs=1e-12) and p == pytest.approx(1.5, rel=1e-9)
    f0, p = richardson(1 / K, f, 1.5)  # known order: the two finest
    assert f0 == pytest.approx(2.0, abs=1e-12)
    assert math.isnan(richardson(1 / K, np.array([1.0, 1.1, 1.05]), None)[0])


def test_convergence_against_reference_fe(tmp_path):
    """The FE reference of the same bar (coarse: 3 x 30 quads, 10 us), errors on L_f."""
    path = _study(tmp_path, 'kind = "convergence"\nresolutions = [3, 4]\n'
                  '[convergence]\nreference = "fe"\nfe_resolution = 3\n')
    r = _cli("study", path, "-o", tmp_path / "fe", "--no-progress")
    assert r.exit_code == 0, r.output
    ds = xr.load_dataset(tmp_path / "fe" / "study.nc")
    assert ds.attrs["reference_label"] == "reference FE 3x30"
    # at 10 us the bar has shortened by ~2.2 mm; DEM and FE agree on L_f to within 1 %
    Lref = float(ds["length_m_reference"])
    assert 29.5e-3 < Lref < 31.0e-3
    assert np.all(np.abs(ds["length_m_error"].values) < 0.01)
    assert "reference FE 3x30" in r.output


@pytest.mark.parametrize("body, key", [
    ('kind = "sweeep"\n[grid]\n"material.yield_stress" = [1e8]', "kind"),
    ('[grid]\n"material.yield_stress" = 4e8', "grid.material.yield_stress"),
    ('resolutions = [3]\n[grid]\n"a.b" = [1]', "grid"),
    ('wrong = 1\nresolutions = [3]', "wrong"),
    ('kind = "convergence"\nresolutions = [3]\n[convergence]\nreference = "finest"',
     "resolutions"),
    ('kind = "convergence"\nresolutions = [3, 4]\n[convergence]\nreference = "exact"',
     "convergence.reference"),
    ('[grid]\n"time.end" = [1e-6]', "grid.time.end"),
])
def test_study_file_refusals(tmp_path, body, key):
    path = _study(tmp_path, body)
    with pytest.raises(SceneError) as e:
        load_study(path)
    assert e.value.key == key and str(path) in str(e.value)
    r = _cli("study", path)
    assert r.exit_code == 2 and f"{key}:" in r.output


def test_fe_reference_refused_for_other_scenes(tmp_path):
    scene = ROOT / "examples" / "plane_strain_impact.toml"
    path = tmp_path / "p.toml"
    path.write_text(f'scene = "{scene}"\nkind = "convergence"\nresolutions = [3, 4]\n'
                    '[convergence]\nreference = "fe"\n')
    r = _cli("study", path)
    assert r.exit_code == 2 and "body.shape" in r.output and "cylinder" in r.output
    bad = tmp_path / "b.toml"
    bad.write_text(f'scene = "{TAYLOR}"\n[grid]\n"lattice.elements_acros" = [3]\n')
    r = _cli("study", bad)  # a bad override key is refused before the cluster starts
    assert r.exit_code == 2 and "elements_acros" in r.output


def test_existing_scheduler_and_command_line_overrides(tmp_path, client):
    """--scheduler ADDRESS runs the points on that cluster (which stays up afterwards), and
    --set applies to every point."""
    path = _study(tmp_path, '[grid]\n"lattice.elements_across" = [3, 4]\n')
    r = _cli("study", path, "-o", tmp_path / "x", "--scheduler", client.scheduler_info()["address"],
             "--set", "material.yield_stress=350e6", "--no-progress")
    assert r.exit_code == 0, r.output
    assert client.scheduler_info()["address"] in r.output.splitlines()[0]
    ds = xr.load_dataset(tmp_path / "x" / "study.nc")
    for f in ds["run_file"].values:
        run = impactdem.open_run(str(f))
        assert "material.yield_stress=350e6" in run.attrs["study_overrides"]
        assert "yield_stress = 350000000.0" in run.attrs["scene_toml"]
    assert client.submit(sum, [1, 2]).result() == 3  # the cluster is still there
