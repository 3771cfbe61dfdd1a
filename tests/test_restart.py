"""Checkpoint and restart: N frames, stop, restart, N more frames is bit-identical to 2N frames
(plain elastic, plastic, failure, contact); the CLI continues a killed run."""

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from impactdem.config import load_scene
from impactdem.engine import Simulation
from impactdem.io import checkpoint as ckpt

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
CASES = {
    "elastic": ("plane_strain_impact.toml", ["output.frames=8", "time.end=4e-6"]),
    "plastic": ("taylor_bar.toml", ["lattice.elements_across=4", "time.end=6e-6",
                                    "output.interval=1e-6"]),
    "failure": ("tension_failure.toml", ["time.end=160e-6", "output.frames=8",
                                         "link_law.model=mls-stress",
                                         "contact.model=coulomb"]),
    "contact": ("two_body_contact.toml", ["time.end=20e-6", "output.frames=8"]),
}


@pytest.mark.parametrize("case", list(CASES))
def test_n_plus_n_frames_equals_2n_bit_for_bit(case, tmp_path):
    name, overrides = CASES[case]
    scene = load_scene(EXAMPLES / name, overrides)
    whole = Simulation(scene)
    whole.run()
    half = scene.output.frames // 2 if scene.output.interval == 0 else 3
    run_path = tmp_path / "run.nc"
    first = Simulation(scene)
    first.run(checkpoint=lambda s, k, d: ckpt.save(s, run_path, k, d), stop_after_frame=half)
    second = Simulation(scene)
    resume = ckpt.load(second, run_path)
    assert resume[0]["frame"] == half
    second.run(resume=resume)
    for key in sorted(whole.state_names):
        a, b = whole.arrays[key], second.arrays[key]
        assert a.shape == b.shape and np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), key
    assert whole.time == second.time
    if case == "failure":
        assert (whole.arrays["intact"] == 0).any()  # the restart crossed fracture events
    if case == "contact":
        assert whole.arrays["pairs"].shape[0] > 0


def test_restart_with_another_scene_is_refused(tmp_path):
    from impactdem.errors import SceneError

    name, overrides = CASES["elastic"]
    scene = load_scene(EXAMPLES / name, overrides)
    sim = Simulation(scene)
    sim.run(checkpoint=lambda s, k, d: ckpt.save(s, tmp_path / "r.nc", k, d),
            stop_after_frame=2)
    other = Simulation(load_scene(EXAMPLES / name, [*overrides, "material.density=7000.0"]))
    with pytest.raises(SceneError, match="different scene"):
        ckpt.load(other, tmp_path / "r.nc")


def _frames(path) -> int:
    try:
        import impactdem

        return impactdem.open_run(path).sizes["time"]
    except Exception:  # not there yet, or mid-write
        return 0


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_cli_restart_after_a_kill_matches_the_uninterrupted_run(tmp_path, sig):
    """``impactdem run`` killed after a few frames (SIGKILL: no handler runs; SIGTERM: handled),
    then ``impactdem run SCENE --restart RUN.nc``: the file ends complete, with the same frames,
    bit for bit, as a run that was never stopped."""
    import impactdem

    scene = str(EXAMPLES / "taylor_bar.toml")
    sets = ["--set", "lattice.elements_across=8", "--set", "output.interval=4e-6"]
    ref, out = tmp_path / "ref.nc", tmp_path / "run.nc"
    cmd = [sys.executable, "-m", "impactdem", "run", scene, *sets, "--no-progress"]
    subprocess.run([*cmd, "-o", str(ref)], check=True, capture_output=True)
    proc = subprocess.Popen([*cmd, "-o", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    t0 = time.time()
    while _frames(out) < 4 and time.time() - t0 < 60 and proc.poll() is None:
        time.sleep(0.05)
    proc.send_signal(sig)
    proc.communicate()
    kept = _frames(out)
    assert 0 < kept < 21, f"{kept} frames when killed"
    r = subprocess.run([*cmd, "--restart", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "restarting" in r.stderr
    a, b = impactdem.open_run(ref), impactdem.open_run(out)
    assert b.attrs["status"] == "complete" and b.attrs["restarts"] == 1
    assert a.sizes["time"] == b.sizes["time"] == 21
    for name in ("position", "velocity", "energy_total", "time"):
        assert np.array_equal(a[name].values, b[name].values), name


def test_checkpoint_without_a_row_schedule_gets_the_restored_operators(tmp_path):
    """A checkpoint written before a link law shared the race-free row schedule (``elastic`` in
    axisymmetry, session 20; here the alumina PCFF scene, whose strain operator is state because
    links fail) has no ``strain.rows``: the restart packs it from the restored operator, not
    keeps the one the fresh set-up built (a rebuild after failure may have outgrown it), and the
    run goes on."""
    from impactdem.engine.schedule import pack_rows_schedule, rows_schedule_fits

    scene = load_scene(EXAMPLES / "alumina_pcff.toml", ["time.end=1e-6",
                                                       "output.interval=2.5e-7"])
    first = Simulation(scene)
    run_path = tmp_path / "run.nc"
    first.run(checkpoint=lambda s, k, d: ckpt.save(s, run_path, k, d), stop_after_frame=2)
    path = ckpt.checkpoint_path(run_path)
    with np.load(path) as z:
        kept = {k: z[k] for k in z.files if k != "state/strain.rows"}
    assert len(kept) == len(np.load(path).files) - 1  # the run did save it
    np.savez(path, **kept)
    second = Simulation(scene)
    # the set-up's schedule, made unusable: it must not survive the restart
    second.arrays["strain.rows"][...] = -1
    resume = ckpt.load(second, run_path)
    a = second.arrays
    assert np.array_equal(a["strain.rows"], pack_rows_schedule(a["strain.ptr"], a["strain.idx"]))
    assert rows_schedule_fits(a["strain.rows"], a["strain.ptr"], a["strain.idx"])
    second.run(resume=resume)
    assert second.time == pytest.approx(scene.time.end)
