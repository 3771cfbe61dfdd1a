"""Reliability (issue 11): no run loses or corrupts a result, every bad input gets a clear answer.

Output paths, the output lock, --overwrite, the status attribute, signals at random moments
(SIGINT, SIGTERM, SIGKILL, compile included), reading a file while it is written, the cost
estimate and its refusal, and the misleading answers the issue lists."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import netCDF4
import numpy as np
import pytest
from click.testing import CliRunner

import impactdem
from impactdem.cli import main
from impactdem.config import load_scene
from impactdem.engine import Simulation
from impactdem.engine.estimate import counts, estimate
from impactdem.io.outpath import OutputLock, sanitise_name

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
ELASTIC = str(EXAMPLES / "elastic_impact.toml")
TAYLOR = str(EXAMPLES / "taylor_bar.toml")
SHORT = ["--set", "time.end=1e-6", "--set", "output.interval=0.5e-6"]
#: A run of ~1000 frames, ~0.05-0.1 s each: long enough to signal at any moment.
LONG = ["--set", "time.end=1e-2", "--set", "output.interval=1e-5"]


def cli(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def _refused(r, *needles, code=2):
    assert r.exit_code == code, r.output
    assert isinstance(r.exception, SystemExit), r.exception
    assert "Traceback" not in r.output
    for n in needles:
        assert n in r.stderr, r.stderr


# -- output paths --------------------------------------------------------------------------

@pytest.fixture
def no_simulation(monkeypatch):
    """Fail the test if a Simulation is built: the path must be refused before any work."""

    def boom(self, *a, **k):
        raise AssertionError("a Simulation was built before the output path was checked")

    monkeypatch.setattr(Simulation, "__init__", boom)


@pytest.mark.parametrize("cmd", ["check", "run"])
def test_missing_directory_is_refused_before_any_work(tmp_path, cmd, no_simulation):
    out = tmp_path / "nope" / "x.nc"
    _refused(cli(cmd, ELASTIC, "-o", out), "output.path", str(out), "does not exist")


@pytest.mark.parametrize("cmd", ["check", "run"])
def test_directory_as_output_is_refused(tmp_path, cmd, no_simulation):
    _refused(cli(cmd, ELASTIC, "-o", tmp_path), "output.path", str(tmp_path), "is a directory")


@pytest.mark.parametrize("cmd", ["check", "run"])
def test_parent_that_is_a_file_is_refused(tmp_path, cmd, no_simulation):
    f = tmp_path / "file"
    f.write_text("x")
    _refused(cli(cmd, ELASTIC, "-o", f / "x.nc"), "output.path", "not a directory")


@pytest.fixture
def readonly_dir(tmp_path):
    """A genuinely read-only directory: a read-only tmpfs mounted on tmp_path/ro. We run as root,
    for whom chmod 0o555 changes nothing, so only a read-only mount is honest; skipped where
    mounting is not permitted."""
    ro = tmp_path / "ro"
    ro.mkdir()
    p = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", str(ro)],
                       capture_output=True, text=True)
    if p.returncode != 0:
        pytest.skip(f"cannot mount a read-only tmpfs here: {p.stderr.strip()}")
    try:
        yield ro
    finally:
        subprocess.run(["umount", str(ro)], capture_output=True)


@pytest.mark.parametrize("cmd", ["check", "run"])
def test_read_only_directory_is_refused(readonly_dir, cmd, no_simulation):
    out = readonly_dir / "x.nc"
    _refused(cli(cmd, ELASTIC, "-o", out), "output.path", str(out), "read-only file system")


def test_existing_file_needs_overwrite(tmp_path):
    out = tmp_path / "a.nc"
    out.write_bytes(b"precious")
    r = cli("run", ELASTIC, "-o", out, *SHORT)
    _refused(r, "output.path", str(out), "exists", "--overwrite")
    assert out.read_bytes() == b"precious"
    check = cli("check", ELASTIC, "-o", out)
    assert check.exit_code == 0 and "run will refuse it without --overwrite" in check.stdout
    r = cli("run", ELASTIC, "-o", out, *SHORT, "--overwrite")
    assert r.exit_code == 0, r.output
    assert impactdem.open_run(out).attrs["status"] == "complete"
    assert not Path(f"{out}.lock").exists()
    assert not list(tmp_path.glob(".*.part"))


@pytest.mark.parametrize("name, stem", [("../x", "x"), ("", "scene"), (".hidden", "hidden"),
                                        ("a/b c", "a_b_c"), ("/etc/passwd", "etc_passwd"),
                                        ("...", "scene")])
def test_scene_names_are_sanitised(name, stem):
    assert sanitise_name(name) == stem


def test_scene_name_cannot_write_outside_the_working_directory(tmp_path, monkeypatch):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    r = cli("run", ELASTIC, "--set", 'name="../escape"', *SHORT)
    assert r.exit_code == 0, r.output
    assert (work / "escape.nc").exists() and not (tmp_path / "escape.nc").exists()
    r = cli("run", ELASTIC, "--set", 'name=""', *SHORT)
    assert r.exit_code == 0, r.output
    assert (work / "scene.nc").exists() and not (work / ".nc").exists()


def test_lock_is_exclusive_and_released(tmp_path):
    out = tmp_path / "x.nc"
    with OutputLock(out):
        with pytest.raises(Exception) as e:
            OutputLock(out).acquire()
        assert str(out) in str(e.value) and str(os.getpid()) in str(e.value)
    with OutputLock(out):  # free again
        pass
    assert not Path(f"{out}.lock").exists()


# -- subprocess runs: second writer, signals, reading while written ------------------------

def _start(out, *extra, env=None):
    return subprocess.Popen(
        [sys.executable, "-m", "impactdem", "run", ELASTIC, "-o", str(out), *LONG, *extra],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env=dict(os.environ, **(env or {})))


def _frames(path) -> int:
    try:
        with netCDF4.Dataset(path) as ds:
            return int(np.isfinite(ds["time"][:].filled(np.nan)).sum())
    except (OSError, KeyError, RuntimeError, IndexError):
        return 0


def _wait_frames(proc, out, n, timeout=120):
    deadline = time.monotonic() + timeout
    while _frames(out) < n:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no frames written"
        time.sleep(0.05)


def _stop(proc, sig):
    proc.send_signal(sig)
    try:
        return proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()


def test_second_writer_is_refused_and_the_first_file_survives(tmp_path):
    """The data-loss case of the issue: a second run on the same path used to truncate the file
    of the first. Now it is refused (exit 2, path named) with or without --overwrite, and the
    first run's file keeps every frame."""
    out = tmp_path / "shared.nc"
    first = _start(out)
    try:
        _wait_frames(first, out, 3)
        c = cli("check", ELASTIC, "-o", out)
        assert c.exit_code == 0 and f"is being written by another run (pid {first.pid})" in \
            c.stdout
        for extra in ([], ["--overwrite"]):
            r = cli("run", ELASTIC, "-o", out, *SHORT, *extra)
            _refused(r, "output.path", str(out), "being written by another run",
                     f"pid {first.pid}")
        n_before = _frames(out)
        _, stderr = _stop(first, signal.SIGINT)
    finally:
        if first.poll() is None:
            first.kill()
    assert first.returncode == 130, stderr
    ds = impactdem.open_run(out)
    assert ds.attrs["status"] == "interrupted"
    assert ds.sizes["time"] >= n_before
    assert np.isfinite(ds["position"].values).all()


def test_file_can_be_read_while_it_is_written(tmp_path):
    """open_run on a growing file: every attempt succeeds (the writer holds no HDF5 lock; a
    read racing a sync is retried), frames only grow and status says running."""
    out = tmp_path / "watched.nc"
    proc = _start(out)
    seen = []
    try:
        _wait_frames(proc, out, 1)
        for _ in range(15):
            ds = impactdem.open_run(out)
            seen.append((ds.sizes["time"], ds.attrs["status"]))
            assert np.isfinite(ds["time"].values).all()
            assert np.isfinite(ds["position"].values).all()
            time.sleep(0.1)
        _stop(proc, signal.SIGINT)
    finally:
        if proc.poll() is None:
            proc.kill()
    sizes = [n for n, _ in seen]
    assert sizes == sorted(sizes) and sizes[-1] > sizes[0]
    assert all(status == "running" for _, status in seen)


SIGNALS = {"SIGINT": (signal.SIGINT, 130, "interrupted"),
           "SIGTERM": (signal.SIGTERM, 143, "terminated"),
           "SIGKILL": (signal.SIGKILL, -9, "killed")}


@pytest.mark.parametrize("name", list(SIGNALS))
def test_signal_at_random_moments_leaves_a_readable_file(tmp_path, name):
    """Three moments per signal, drawn at random (seeded, printed) between 0.3 s and 3 s after
    the start, which spans the imports, the set-up and the first frames (the first ~0.1 s is
    the Python interpreter starting, before any impactdem code can install a handler).
    Whatever the moment: no traceback, the documented exit status, and either no file (killed
    before the writer started) or a readable file whose status says what happened and whose
    frames are all finite."""
    sig, code, status = SIGNALS[name]
    rng = random.Random(f"impactdem-{name}")
    for k in range(3):
        delay = rng.uniform(0.3, 3.0)
        out = tmp_path / f"{name}-{k}.nc"
        proc = _start(out)
        time.sleep(delay)
        stdout, stderr = _stop(proc, sig)
        print(f"{name} after {delay:.2f} s: exit {proc.returncode}, {_frames(out)} frames")
        assert proc.returncode in (code, 0), stderr  # 0 only if it finished first (it cannot)
        assert "Traceback" not in stderr, stderr
        if not out.exists():
            assert sig == signal.SIGKILL or "nothing was written" in stderr, stderr
            continue
        ds = impactdem.open_run(out)
        assert ds.attrs["status"].startswith(status)
        assert np.isfinite(ds["position"].values).all()
        if sig != signal.SIGKILL:
            assert f"{ds.sizes['time']} frames kept" in stderr
        assert not Path(f"{out}.lock").exists() or sig == signal.SIGKILL


@pytest.mark.parametrize("name", ["SIGINT", "SIGTERM"])
def test_signal_during_the_first_numba_compile_exits_cleanly(tmp_path, name):
    """A fresh numba cache makes the process compile every kernel (several seconds: the set-up
    kernels, then the step kernel on the first call of the run, after the file is created); the
    signal arrives inside the compiler: exit 130 / 143, one line, no traceback, and either
    nothing written or a file whose status says what happened."""
    sig, code, status = SIGNALS[name]
    out = tmp_path / "compile.nc"
    cache = tmp_path / "numba-cache"
    proc = _start(out, env={"NUMBA_CACHE_DIR": str(cache)})
    # the first kernel written to the fresh cache: past the imports, inside the compile (which
    # goes on for seconds); waiting for it rather than a fixed time keeps the test on a loaded
    # machine, where the imports alone can take longer than 1.6 s
    deadline = time.monotonic() + 60
    while not any(cache.rglob("*.nbi")) and time.monotonic() < deadline:
        assert proc.poll() is None, "the run ended before compiling"
        time.sleep(0.02)
    time.sleep(0.2)
    assert proc.poll() is None and _frames(out) <= 1
    _, stderr = _stop(proc, sig)
    assert proc.returncode == code, stderr
    assert "Traceback" not in stderr and "numba" not in stderr.lower(), stderr
    if out.exists():
        assert impactdem.open_run(out).attrs["status"] == status
        assert "frames kept" in stderr
    else:
        assert "during set-up; nothing was written" in stderr, stderr


def test_sigkill_after_frames_marks_the_file_running_and_keeps_them(tmp_path):
    out = tmp_path / "killed.nc"
    proc = _start(out)
    _wait_frames(proc, out, 4)
    _stop(proc, signal.SIGKILL)
    ds = impactdem.open_run(out)
    # the file says running; no live writer holds its lock, so open_run reports the kill
    assert ds.attrs["status"].startswith("killed")
    assert ds.sizes["time"] >= 4
    # and the next run on that path is not blocked by a stale lock
    r = cli("run", ELASTIC, "-o", out, *SHORT, "--overwrite")
    assert r.exit_code == 0, r.output


# -- size: estimate before the lattice is built --------------------------------------------

@pytest.mark.parametrize("scene", sorted(EXAMPLES.glob("*.toml")), ids=lambda p: p.stem)
def test_counts_from_the_extent_are_exact(scene):
    """Exact for shapes that fill their box (cylinder, rectangle); for other shapes (holes,
    polygons, several bodies) the box count times the filled fraction, within 10 % (the
    boundary cells make the difference)."""
    from impactdem.engine.estimate import BOX_SHAPES

    sc = load_scene(scene)
    n, nl, R = counts(sc)
    shape = sc.shape
    lat = shape.build_lattice(sc.lattice) if hasattr(shape, "build_lattice") else \
        sc.lattice.build(shape)
    assert R == lat.section_radius
    shapes = getattr(shape, "shapes", (shape,))
    if all(s.name in BOX_SHAPES for s in shapes):
        assert (n, nl) == (lat.n_elements, lat.n_links)
    else:
        assert n == pytest.approx(lat.n_elements, rel=0.1)
        assert nl == pytest.approx(lat.n_links, rel=0.1)


def test_estimate_scales_the_state_of_a_small_copy():
    """State bytes of a 6,120-element Taylor bar from a ~1,500-element copy, within 5 % of the
    arrays actually allocated (the arrays are per element or per link, so the scaling is
    linear up to the per-column end effects)."""
    sc = load_scene(TAYLOR, ["lattice.elements_across=24"])
    est = estimate(sc)
    sim = Simulation(sc)
    actual = sum(v.nbytes for v in sim.arrays.values() if isinstance(v, np.ndarray))
    assert est.elements == sim.lattice.n_elements
    assert est.state_bytes == pytest.approx(actual, rel=0.05)
    assert est.peak_bytes > est.state_bytes
    assert est.steps >= est.steps_initial


def test_a_billion_elements_is_refused_quickly_with_the_numbers():
    t0 = time.perf_counter()
    r = cli("run", TAYLOR, "--set", "lattice.elements_across=11000", "-o", "/tmp/never.nc")
    _refused(r, "lattice", "GiB", "1,060,999,500 elements", "--force")
    assert not Path("/tmp/never.nc").exists()
    c = cli("check", TAYLOR, "--set", "lattice.elements_across=11000")
    _refused(c, "lattice", "GiB", "available")
    print(f"refused in {time.perf_counter() - t0:.1f} s")


def test_run_refuses_above_the_available_memory_unless_forced(tmp_path, monkeypatch):
    """With the pre-flight threshold at 0 and 1 MB "available", the elastic example (about 1 MiB
    at set-up) is refused with the numbers; --force runs it."""
    import impactdem.cli as cli_mod
    import impactdem.engine.estimate as est_mod

    monkeypatch.setattr(cli_mod, "PREFLIGHT_ELEMENTS", 0)
    monkeypatch.setattr(est_mod, "available_memory", lambda: 1e5)
    out = tmp_path / "big.nc"
    r = cli("run", ELASTIC, "-o", out, *SHORT)
    _refused(r, "lattice", "627 elements", "GiB are available", "--force")
    assert not out.exists() and not Path(f"{out}.lock").exists()
    ok = cli("run", ELASTIC, "-o", out, *SHORT, "--force")
    assert ok.exit_code == 0, ok.output
    assert "estimate: memory at set-up" in ok.stderr


def test_too_many_frames_refused_before_allocation():
    _refused(cli("check", ELASTIC, "--set", "output.interval=1e-15"), "output.interval",
             "frames", "1,000,000")


# -- misleading answers of the issue --------------------------------------------------------

@pytest.mark.parametrize("override, needles", [
    ("initial.velocity=[0.0, nan]", ["initial.velocity[1]", "finite"]),
    ("material.density=inf", ["material.density", "finite"]),
    ("body.radius=-inf", ["body.radius", "finite"]),
    ("time.end=nan", ["time.end", "finite"]),
    ("lattice.section_radius=inf", ["lattice.section_radius", "finite"]),
    ("output.fields=['position', 'bogus']", ["output.fields", "'bogus'", "allowed: position"]),
    ("material.density.x=1", ["material.density.x", "cannot be set"]),
])
def test_bad_values_are_refused_with_the_key(override, needles):
    _refused(cli("check", ELASTIC, "--set", override), *needles)


def test_binary_scene_file_is_refused(tmp_path):
    p = tmp_path / "garbage.toml"
    p.write_bytes(bytes(range(256)) * 4)
    _refused(cli("check", p), str(p), "scene", "not a text")


def test_plane_strain_says_which_fields_it_cannot_write(tmp_path):
    r = cli("check", EXAMPLES / "plane_strain_impact.toml")
    assert r.exit_code == 0, r.output
    assert "not writing strain (no model of this plane-strain scene computes a deformation " \
        "gradient" in r.stdout
    assert "not writing plastic_strain, stress (no model of this scene declares them" in r.stdout


def test_switching_the_link_law_drops_the_old_parameters():
    """--set link_law.model=mls-shear on the Taylor scene: alpha (of mls-stress) is dropped with
    a note, and the refusal that remains is the physical one."""
    r = cli("check", TAYLOR, "--set", "link_law.model=mls-shear")
    _refused(r, "link_law.model", "unstable in axisymmetry")
    assert "alpha" not in r.stderr
    ok = cli("check", TAYLOR, "--set", "link_law.model=mls-shear", "--set",
             "allow_unstable=true", "--set", "lattice.elements_across=4")
    assert ok.exit_code == 0, ok.output
    assert "link_law.alpha dropped: 'mls-shear' has no such parameter" in ok.stdout


def test_model_without_parameters_says_so(tmp_path):
    r = cli("check", ELASTIC, "--set", "link_law.stiffness=1")
    _refused(r, "link_law.stiffness", "unknown key")


@pytest.mark.parametrize("args, needles", [
    (["--links", "-5"], ["--links", "-5"]), (["--links", "0"], ["--links"]),
    (["--repeat", "0"], ["--repeat"]), (["--links", "x"], ["--links"])])
def test_bench_bad_arguments(args, needles):
    r = cli("bench", *args)
    assert r.exit_code == 2 and "Traceback" not in r.output
    for n in needles:
        assert n in r.output


@pytest.fixture(scope="module")
def plane_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("ps") / "ps.nc"
    r = cli("run", EXAMPLES / "plane_strain_impact.toml", "-o", out, "--set", "time.end=1e-6",
            "--set", "output.interval=0.5e-6")
    assert r.exit_code == 0, r.output
    return out


def test_plot_frame_out_of_range(plane_run):
    _refused(cli("plot", plane_run, "--frame", "99"), "--frame", "3 frames")


def test_plot_fe_only_where_a_reference_exists(plane_run):
    _refused(cli("plot", plane_run, "--fe", "2"), "--fe", "no reference solution", "rectangle")


def test_plot_to_a_missing_directory(plane_run, tmp_path):
    _refused(cli("plot", plane_run, "-o", tmp_path / "no" / "x.png"), "does not exist")


def test_check_pilot_runs_a_coarse_copy_with_the_same_time_step_law():
    r = cli("check", ELASTIC, "--pilot", "--set", "time.end=4e-6")
    assert r.exit_code == 0, r.output
    line = next(ln for ln in r.stdout.splitlines() if "steps with the auto step" in ln)
    n = int(line.split("pilot run of ")[1].split()[0])
    assert 300 <= n <= 627  # a copy of about PILOT_ELEMENTS = 600 elements
    steps, s = (float(v) for v in line.rsplit(":", 1)[1].split("/"))
    initial = next(ln for ln in r.stdout.splitlines() if "estimate: steps at the initial dt"
                   in ln)
    assert steps >= int(initial.rsplit(":", 1)[1]) and 0 < s <= 1


def test_progress_is_a_line_per_frame_when_stderr_is_not_a_terminal(tmp_path):
    r = cli("run", ELASTIC, "-o", tmp_path / "p.nc", "--set", "time.end=2e-6",
            "--set", "output.interval=0.5e-6")
    assert r.exit_code == 0, r.output
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("frame ")]
    assert len(lines) == 4
    assert "t 2.000000e-06 s" in lines[-1] and "dt " in lines[-1] and "kinetic" in lines[-1]
    quiet = cli("run", ELASTIC, "-o", tmp_path / "q.nc", "--set", "time.end=2e-6",
                "--no-progress")
    assert not [ln for ln in quiet.stderr.splitlines() if ln.startswith("frame ")]


def test_estimate_of_a_lattice_that_cannot_be_coarsened(monkeypatch):
    """A lattice model without ``section_radius`` (a plugin's, say) is not rebuilt for the
    estimate: measured per-element constants instead, and the rate is unknown."""
    import attrs as _attrs

    import impactdem.engine.estimate as est_mod

    sc = load_scene(TAYLOR, ["lattice.elements_across=128"])

    def no_evolve(inst, **changes):
        if "section_radius" in changes:
            raise TypeError("no such parameter")
        return _attrs.evolve(inst, **changes)

    monkeypatch.setattr(est_mod.attrs, "evolve", no_evolve)
    e = est_mod.estimate(sc)
    assert e.compression_basis.startswith("uncalibrated")
    assert e.elements == 143_680
    assert e.peak_bytes == pytest.approx(0.19 * 2 ** 30, rel=0.1)  # the calibrated value
    assert np.isnan(e.seconds_per_element_step) and e.steps_initial > 0


def test_health_warns_once_when_breaks_put_energy_in():
    """The health check stops on energy growth; a fracture bucket below -10 % of the largest
    energy (topology events that left more potential energy than they removed) is warned of
    once: the run goes on, but says its results are suspect."""
    import warnings

    from impactdem.engine.simulation import HealthMonitor

    sim = Simulation(load_scene(ELASTIC))
    health = HealthMonitor(0.02, "off", sim)
    base = {"kinetic": 1.0, "elastic": 0.0, "boundary_potential": 0.0, "boundary_work": 0.0,
            "plastic_work": 0.0, "fracture": 0.0, "total": 1.0}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        health.check(sim, base, 0.0)
        health.check(sim, dict(base, fracture=-0.05), 1e-6)  # -5 %: within the band
        assert not caught
        health.check(sim, dict(base, fracture=-0.2), 2e-6)
        health.check(sim, dict(base, fracture=-0.3), 3e-6)  # once
        assert len(caught) == 1 and "fracture energy is negative" in str(caught[0].message)


def test_a_signal_while_the_run_file_is_created_waits_for_the_writer():
    """The run file exists (status ``running``) a moment before the command holds its writer;
    a signal in that moment used to leave the file ``running`` with no writer (the slow fault
    campaign hit it under load). Inside ``_Signals.deferred`` the signal is held: the block
    finishes, then the cleanup runs and the command exits 130."""
    script = (
        "import os, signal\n"
        "from impactdem.cli import _Signals\n"
        "def cleanup(what):\n"
        "    print('cleanup', what, flush=True)\n"
        "    return 'closed'\n"
        "with _Signals(cleanup) as sig:\n"
        "    with sig.deferred():\n"
        "        os.kill(os.getpid(), signal.SIGINT)\n"
        "        print('inside', flush=True)\n"
        "    print('after', flush=True)\n")
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 130, r.stderr
    assert r.stdout.split() == ["inside", "cleanup", "interrupted"]
    assert "closed" in r.stderr
