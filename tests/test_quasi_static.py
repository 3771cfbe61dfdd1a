"""Quasi-static relaxation route of the PCFF scene (docs/theory.md §12, validation §11.2.1):
the ``controlled-velocity`` boundary and its between-chunk controller, on the coarse
plane-strain specimen of tests/test_alumina_pcff.py (R = 0.25 mm, ~5 s a run)."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from impactdem.analysis import pcff, scenes
from impactdem.analysis.pcff_scene import PCFFConfig, pcff_scene, run_to_file
from impactdem.errors import SceneError
from impactdem.io import checkpoint as ckpt

#: seed 5 of the coarse specimen has one isolated pre-peak break (at 36.8 us, nothing else for
#: 15 us), then the burst; seeds 0-4 go straight into the burst (no hold)
COARSE = dict(section_radius=0.25e-3, end_strain=1.2, seed=5)


@pytest.fixture(scope="module")
def relaxed(tmp_path_factory):
    path = tmp_path_factory.mktemp("qs") / "relax.nc"
    summary = run_to_file(pcff_scene(PCFFConfig(quasi_static="relax", **COARSE)), path)
    ds = xr.open_dataset(path)
    yield ds, summary
    ds.close()


def test_holds_and_damps_after_an_isolated_break(relaxed):
    """After the isolated break the platen comes to rest (its row's velocity exactly 0) and the
    damping brings KE/U below the 1e-4 threshold during the hold; the loading then resumes and
    the burst comes later, undamped (the controller is off at the end)."""
    ds, s = relaxed
    assert s["relax_holds"] >= 1 and s["relax_phase"] == "off"
    sp = pcff.specimen(ds)
    top = pcff._driven(ds, sp["axis"])
    v = np.asarray(ds["velocity"].values[:, top, sp["axis"]])
    t = np.asarray(ds["time"].values)
    held = np.flatnonzero((np.abs(v).max(axis=1) == 0.0) & (t > 20e-6))
    assert held.size >= 4  # at least 1 us at rest (frames 0.25 us apart)
    ke = np.asarray(ds["energy_kinetic"].values)
    u = np.asarray(ds["energy_elastic"].values)
    assert (ke[held] / u[held]).min() < 1e-4
    assert float(np.abs(v[-1]).min()) == pytest.approx(1.0, rel=1e-12)  # back at full speed
    # no break while held: the burst comes after the hold and starts from a quasi-static state
    bt = np.asarray(ds["break_time"].values)
    assert not ((bt >= t[held[0]]) & (bt <= t[held[-1]])).any()
    assert pcff.peak(ds)["ke_over_elastic_at_events"] < 1e-3


def test_damping_is_booked_and_the_balance_closes(relaxed):
    """The damping work is in the dissipated bucket (with the contact dashpot's), positive and
    a small fraction of the boundary work; the run's balance within 1 %."""
    ds, s = relaxed
    w = s["relax_damping_work_J"]
    dissipated = float(ds["energy_dissipated"].values[-1])
    work = float(ds["energy_boundary_work"].values[-1])
    assert 0.0 < w <= dissipated * (1 + 1e-12)
    assert w < 0.01 * work
    assert abs(s["energy_balance_error"]) < 0.01
    assert abs(pcff.energy_partition(ds)["balance_error"]) < 0.01


def _sim(route: str, end: float):
    data = pcff_scene(PCFFConfig(quasi_static=route, **COARSE))
    data["time"]["end"] = end
    return scenes.make(data)


def test_route_none_renders_no_controller_and_relax_without_events_is_bit_identical():
    """Route none: no controller, no relaxation kernel in the generated step module. Before the
    first break the relax route never acts (speed factor exactly 1, damping 0), so its state is
    the plain route's bit for bit (s x 1.0 and + 0.0 change no float)."""
    plain, relax = _sim("none", 20e-6), _sim("relax", 20e-6)
    assert plain.controllers == [] and len(relax.controllers) == 1
    src = open(plain.module.__file__).read()
    assert "relaxation" not in src and "control" not in src
    assert "relaxation_damping" in open(relax.module.__file__).read()
    plain.run()
    relax.run()
    for key in ("x", "v", "f", "energy"):
        assert np.array_equal(plain.arrays[key], relax.arrays[key]), key


def test_restart_mid_hold_is_bit_identical(tmp_path):
    """Checkpoint in the hold (frame at 40 us: the platen at rest and damped), restart: the
    controller's state goes through the driver state, the schedule and the damping through the
    boundary's state array; the end state equals the uninterrupted run's."""
    end = 46e-6
    whole = _sim("relax", end)
    whole.run()
    path = tmp_path / "run.nc"
    first = _sim("relax", end)
    first.run(checkpoint=lambda s, k, d: ckpt.save(s, path, k, d), stop_after_frame=160)
    assert first.controllers[0].phase == 2  # in the hold when stopped
    second = _sim("relax", end)
    second.run(resume=ckpt.load(second, path))
    for key in sorted(whole.state_names):
        a, b = whole.arrays[key], second.arrays[key]
        assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), key
    assert np.array_equal(whole.controllers[0].state(), second.controllers[0].state())


def test_bad_route_names_the_key_and_the_allowed_values():
    with pytest.raises(SceneError) as err:
        PCFFConfig(quasi_static="damped")
    msg = str(err.value)
    assert "quasi_static" in msg and "none" in msg and "relax" in msg and "damped" in msg
