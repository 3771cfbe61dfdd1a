"""Threads (issue 12): the parallel step gives the same forces for any thread count.

The link loops run in chunks whose colours touch disjoint elements (engine/schedule.py), so every
element adds its link forces in the same order at 1 and 2 threads: positions and velocities are
bit-identical; energies summed per thread (the stress update's reduction) agree to round-off.
The serial module (``--threads 1``) adds in the same order but is compiled separately (LLVM may
contract / vectorise differently under fastmath), so it agrees to round-off.

The 1-vs-2-thread runs need NUMBA_NUM_THREADS >= 2, which is fixed when numba starts: they run in
a subprocess with NUMBA_NUM_THREADS=2 (on a one-core machine the two threads share it; the
results do not depend on that).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from impactdem.engine import threads
from impactdem.engine.schedule import (
    check_schedule,
    link_schedule,
    pack_rows_schedule,
    rows_schedule,
    rows_schedule_fits,
    unpack_rows_schedule,
)
from impactdem.errors import SceneError

ROOT = Path(__file__).resolve().parents[1]

WORKER = r"""
import json, sys, tomllib
import numba, numpy as np
from impactdem.bench import bench_simulation, crushed_block
from impactdem.config import scene_from_dict
from impactdem.engine import Simulation, codegen
from impactdem.plugins import get_plugins

root, out = sys.argv[1], sys.argv[2]
reg = get_plugins().registry

def toml(name, **edit):
    data = tomllib.load(open(f"{root}/examples/{name}.toml", "rb"))
    for key, val in edit.items():
        sec, k = key.split("__")
        data.setdefault(sec, {})[k] = val
    return data

def taylor():  # K = 8, the first 6 us of the impact (plastic flow at the corner), 3 frames
    sim = Simulation(scene_from_dict(toml("taylor_bar", lattice__elements_across=8,
                                          time__end=6e-6, output__frames=3), reg))
    return sim, lambda: sim.run()

def elastic():  # free elastic block, 2e4 links, randomly strained, 60 steps
    sim = bench_simulation(20_000)
    return sim, lambda: sim.advance(60, sim.dt)

def fracture_h():  # Mode H (mls-stress) block whose upper half is stretched 0.06 % along x at
    # t = 0: a third of the links break over the steps, so the strain operator is rebuilt
    data = {"body": {"shape": "rectangle", "width": 0.03, "height": 0.03},
            "lattice": {"elements_across": 60}, "link_law": {"model": "mls-stress"},
            "material": {"model": "elastic", "density": 7800.0, "youngs_modulus": 200e9,
                         "poisson_ratio": 0.3},
            "failure": {"model": "max-stress", "tensile_strength": 100e6,
                        "compressive_strength": 1e9},
            "time": {"end": 1e-6}}
    sim = Simulation(scene_from_dict(data, reg))
    X = sim.arrays["X"]
    sim.arrays["x"][:, 0] = X[:, 0] * (1.0 + 6e-4 * (X[:, 1] > X[:, 1].mean()))
    rows = sim.arrays["strain.rows"].copy()
    nnz = int(sim.arrays["strain.ptr"][-1])

    def go():
        sim.advance(40, sim.dt)
        a = sim.arrays
        sim.rebuilt = {"nnz_before": nnz, "nnz_after": int(a["strain.ptr"][-1]),
                       "rows_kept": bool(np.array_equal(rows, a["strain.rows"])),
                       "rows_fit": bool(rows_schedule_fits(a["strain.rows"], a["strain.ptr"],
                                                           a["strain.idx"]))}
    return sim, go

def ring():  # axisymmetric elastic rod onto a wall: hoop terms scattered through the strain
    # operator (mls-shear's and mls-stress-3d's scatters: tests/test_parallel_variants.py)
    sim = Simulation(scene_from_dict(toml("elastic_impact", lattice__elements_across=16), reg))
    return sim, lambda: sim.advance(60, sim.dt)

def crush():  # a block squeezed 1 % at t = 0 with contact and friction: the links break in
    # compression (the virial stress's check) and the broken pairs push apart through the
    # contact law; tension breaks run through the whole step in fracture_h
    sim = crushed_block(40, steps=0)

    def go():
        sim.advance(60, sim.dt)
        a = sim.arrays
        start, order, cptr, _ = link_schedule(a["pairs"])
        e = sim.energies()
        sim.rebuilt = {"pairs": int(a["pairs"].shape[0]), "chunks": int(order.shape[0]),
                       "colours": int(cptr.shape[0] - 1),
                       "sliding": int(np.count_nonzero(a["pair_state"][:, 0])),
                       "friction": float(e["friction"])}
    return sim, go

from impactdem.engine.schedule import link_schedule, pack_rows_schedule, rows_schedule_fits
result = {}
for name, make in (("taylor", taylor), ("elastic", elastic), ("fracture_h", fracture_h),
                   ("ring", ring), ("crush", crush)):
    runs = {}
    for label, parallel, nthreads in (("serial", False, 1), ("p1", True, 1), ("p2", True, 2),
                                      ("p2again", True, 2)):
        numba.set_num_threads(nthreads)
        sim, go = make()
        sim.module = codegen.build(sim.kernels, sim.arg_names, dim=sim.arrays["x"].shape[1],
                                   parallel=parallel)
        assert sim.module.PARALLEL == parallel
        go()
        a = sim.arrays
        e = sim.energies()
        runs[label] = {"x": a["x"].tolist(), "v": a["v"].tolist(),
                       "energy": [e[k] for k in sorted(e)],
                       "events": [list(ev) for ev in getattr(sim, "events", [])],
                       "rebuilt": getattr(sim, "rebuilt", None),
                       "kernels": [line.split(" import ")[1].split(" as ")[0]
                                   for line in open(sim.module.SOURCE_PATH).read().splitlines()
                                   if line.startswith("from impactdem.models")]}
    result[name] = runs
# the run's own thread choice (engine/thread_choice.py), made to probe at every chunk, in pieces
# of 7 steps cut out of the chunks
import functools
import impactdem.engine.simulation as simulation_module
from impactdem.engine.thread_choice import ThreadChoice
simulation_module.ThreadChoice = functools.partial(ThreadChoice, samples=1, hold=1, max_hold=1,
                                                   probe_steps=7)
numba.set_num_threads(2)
sim, go = taylor()
sim.module = codegen.build(sim.kernels, sim.arg_names, parallel=True)
sim._thread_choice = True
summary = go()
result["chosen"] = {"x": sim.arrays["x"].tolist(), "v": sim.arrays["v"].tolist(),
                    "steps_at": {str(k): v for k, v in summary["steps_per_thread_count"].items()}}
from impactdem.engine.parallel_scatter import scatter_dEdF_scheduled
sim, _ = taylor()
a = sim.arrays
T = np.random.default_rng(0).standard_normal((sim.lattice.n_elements, 2, 2))
ops = [a[k] for k in ("strain.ptr", "strain.idx", "strain.grad", "strain.sign")]
scat = {}
for nthreads in (1, 2):
    numba.set_num_threads(nthreads)
    f = np.zeros_like(a["f"])
    scatter_dEdF_scheduled(f, T, *ops, pack_rows_schedule(*ops[:2]))
    scat[f"p{nthreads}"] = f.tolist()
result["scatter"] = scat
json.dump(result, open(out, "w"))
"""


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("threads") / "runs.json"
    env = dict(os.environ, NUMBA_NUM_THREADS="2")
    subprocess.run([sys.executable, "-c", WORKER, str(ROOT), str(out)], env=env, check=True,
                   cwd=ROOT, timeout=900)
    return json.loads(out.read_text())


SCENES = ["taylor", "elastic", "fracture_h", "ring", "crush"]


@pytest.mark.parametrize("scene", SCENES)
def test_one_and_two_threads_give_bit_identical_motion(runs, scene):
    """Parallel module at 1 and 2 threads, and twice at 2: x, v and the break events equal bit
    for bit; energies (per-thread reductions in the stress update) to 1e-12 of the largest."""
    r = runs[scene]
    for other in ("p2", "p2again"):
        assert np.array_equal(r["p1"]["x"], r[other]["x"]), other
        assert np.array_equal(r["p1"]["v"], r[other]["v"]), other
        assert r["p1"]["events"] == r[other]["events"]
        e1, e2 = np.array(r["p1"]["energy"]), np.array(r[other]["energy"])
        assert np.allclose(e1, e2, rtol=0, atol=1e-12 * np.abs(e1).max())
    assert np.array_equal(r["p2"]["energy"], r["p2again"]["energy"])  # run to run, same count
    if scene.startswith("fracture") or scene == "crush":
        assert len(r["p1"]["events"]) > 0  # the comparison did include links breaking


@pytest.mark.parametrize("scene, kernels", [
    ("taylor", {"element_stress_forces_parallel", "wall_forces_deformed_parallel",
                "j2_hencky_stress_parallel", "apply_gradient_parallel"}),
    ("ring", {"hoop_forces_parallel", "wall_forces_deformed_parallel"}),
    ("crush", {"spring_dashpot_coulomb_parallel"})])
def test_parallel_module_runs_the_element_passes_on_the_threads(runs, scene, kernels):
    """The scenes above compare what the parallel module runs: its element passes (stress
    scatter, hoop terms, wall) and its contact pairs are the kernels' ``_parallel`` variants
    (no one-thread pass over every element or pair), and the serial module imports none of
    them."""
    assert kernels <= set(runs[scene]["p2"]["kernels"])
    assert not any(k.endswith("_parallel") for k in runs[scene]["serial"]["kernels"])


def test_mode_h_row_schedule_survives_the_operator_rebuild(runs):
    """Mode H's parallel stress scatter runs in the row colours of ``strain.rows``, set up from
    the intact operator. Links breaking rebuild the operator (fewer stencil entries); the
    schedule still fits (every colour's chunks touch disjoint elements: checked by
    ``rows_schedule_fits`` on the rebuilt rows), so the engine keeps it, in the serial and the
    parallel run alike (and a restart, which restores it, steps alike)."""
    for label in ("serial", "p1", "p2"):
        rb = runs["fracture_h"][label]["rebuilt"]
        assert rb["nnz_after"] < rb["nnz_before"] and rb["nnz_after"] > 0  # partly broken
        assert rb["rows_fit"] and rb["rows_kept"]


def test_contact_pairs_ran_in_chunks_on_both_threads(runs):
    """The crush scene's bit-identity (above) covers contact as the threads run it: the broken
    pairs are in contact and sliding (friction dissipated), and the pair schedule had chunks
    of one colour to share between the threads, in the serial and the parallel runs alike."""
    for label in ("serial", "p1", "p2"):
        rb = runs["crush"][label]["rebuilt"]
        assert rb["pairs"] > 1000 and rb["sliding"] > 100 and rb["friction"] > 0.0
        assert rb["chunks"] >= 4 and rb["colours"] <= rb["chunks"] // 2


def test_thread_count_chosen_between_chunks_keeps_the_motion(runs):
    """The default run switches between 1 and 2 threads (here it probes at every chunk, in
    7-step pieces cut out of the chunk at the chunk's dt): the parallel module moves the elements
    bit for bit alike at either count and a chunk cut in pieces steps as the whole chunk, so the
    positions and velocities equal the 2-thread run's exactly, and both counts took steps."""
    chosen, p2 = runs["chosen"], runs["taylor"]["p2"]
    assert chosen["x"] == p2["x"] and chosen["v"] == p2["v"]
    assert chosen["steps_at"]["1"] > 0 and chosen["steps_at"]["2"] > 0


@pytest.mark.parametrize("scene", SCENES)
def test_serial_module_agrees_with_parallel_to_round_off(runs, scene):
    """The serial module (``--threads 1``) against the parallel one: positions within 1e-9 of
    the largest displacement (round-off, 1e-16 per operation, grown over the runs' 40-400
    steps; the motion itself is 9 orders larger), the same break events (same links, times
    within 1e-9 relative)."""
    r = runs[scene]
    x_s, x_p = np.array(r["serial"]["x"]), np.array(r["p2"]["x"])
    v_s = np.array(r["serial"]["v"])
    scale = np.abs(v_s).max() + 1e-300
    assert np.abs(x_s - x_p).max() <= 1e-9 * np.abs(x_s).max()
    assert np.abs(v_s - np.array(r["p2"]["v"])).max() <= 1e-9 * scale
    ev_s, ev_p = r["serial"]["events"], r["p2"]["events"]
    assert [e[1:] for e in ev_s] == [e[1:] for e in ev_p]
    assert np.allclose([e[0] for e in ev_s], [e[0] for e in ev_p], rtol=1e-9, atol=0)


def _square_links(nx: int, ny: int, rng=None) -> np.ndarray:
    idx = np.arange(nx * ny).reshape(ny, nx)
    links = np.concatenate([np.stack([idx[:, :-1].ravel(), idx[:, 1:].ravel()], 1),
                            np.stack([idx[:-1, :].ravel(), idx[1:, :].ravel()], 1),
                            np.stack([idx[:-1, :-1].ravel(), idx[1:, 1:].ravel()], 1)])
    links = links[np.lexsort((links[:, 1], links[:, 0]))]
    if rng is not None:
        links = links[rng.permutation(links.shape[0])]
    return links.astype(np.int64)


@pytest.mark.parametrize("shuffled", [False, True])
def test_link_schedule_colours_touch_disjoint_elements(shuffled):
    """Every link in exactly one chunk; within a colour no two chunks share an element. A sorted
    lattice needs two colours; a shuffled link list is still race-free (more colours)."""
    links = _square_links(120, 100, np.random.default_rng(0) if shuffled else None)
    start, order, cptr, e = link_schedule(links)
    assert start[0] == 0 and start[-1] == links.shape[0] and np.all(np.diff(start) > 0)
    assert sorted(order.tolist()) == list(range(start.size - 1)) and e.size == start.size - 1
    check_schedule(start, order, cptr, lambda c: links[start[c]:start[c + 1]].ravel())
    if not shuffled:
        assert cptr.size - 1 == 2 and start.size - 1 > 16
    else:
        assert cptr.size - 1 > 2


def test_rows_schedule_colours_touch_disjoint_elements():
    """The CSR variant (a scatter over stencil rows): rows covered once, colours disjoint."""
    links = _square_links(150, 90)
    n = 150 * 90
    both = np.concatenate([links, links[:, ::-1]])
    both = both[np.lexsort((both[:, 1], both[:, 0]))]
    ptr = np.searchsorted(both[:, 0], np.arange(n + 1)).astype(np.int64)
    idx = both[:, 1].copy()
    start, order, cptr, _ = rows_schedule(ptr, idx)
    assert start[0] == 0 and start[-1] == n and np.all(np.diff(start) > 0)

    def touched(c):
        rows = np.arange(start[c], start[c + 1])
        return np.concatenate([rows, idx[ptr[start[c]]:ptr[start[c + 1]]]])

    check_schedule(start, order, cptr, touched)
    assert cptr.size - 1 == 2


def test_packed_row_schedule_is_renewed_when_a_stencil_outgrows_it():
    """``rows_schedule_fits``: true for the stencil the schedule was made for and for any subset
    of it (entries removed); false once a row reaches the elements of a chunk of its own colour,
    and the schedule packed anew for that stencil is race-free again."""
    links = _square_links(150, 90)
    n = 150 * 90
    both = np.concatenate([links, links[:, ::-1]])
    both = both[np.lexsort((both[:, 1], both[:, 0]))]
    ptr = np.searchsorted(both[:, 0], np.arange(n + 1)).astype(np.int64)
    idx = both[:, 1].copy()
    rows = pack_rows_schedule(ptr, idx)
    start, _, cptr = unpack_rows_schedule(rows)
    assert rows_schedule_fits(rows, ptr, idx)
    keep = np.random.default_rng(1).random(idx.size) > 0.3  # links broken: a subset
    sub_ptr = np.concatenate([[0], np.cumsum(np.add.reduceat(keep, ptr[:-1]))]).astype(np.int64)
    assert rows_schedule_fits(rows, sub_ptr, idx[keep])
    grown = idx.copy()
    grown[0] = n - 1  # row 0 (first chunk) reaches the last element: its interval spans all
    assert cptr.size - 1 == 2 and start.size - 1 >= 4  # so it meets a chunk of its own colour
    assert not rows_schedule_fits(rows, ptr, grown)
    new = pack_rows_schedule(ptr, grown)
    assert rows_schedule_fits(new, ptr, grown)
    s2, o2, c2 = unpack_rows_schedule(new)

    def touched(c):
        r = np.arange(s2[c], s2[c + 1])
        return np.concatenate([r, grown[ptr[s2[c]]:ptr[s2[c + 1]]]])

    check_schedule(s2, o2, c2, touched)


def test_thread_count_errors_name_the_setting(monkeypatch):
    """--threads / IMPACTDEM_THREADS: whole numbers 1..NUMBA_NUM_THREADS, else a SceneError
    naming the option or the variable and the allowed range."""
    monkeypatch.delenv(threads.ENV, raising=False)
    assert threads.requested() == threads.available()
    assert threads.requested(1) == 1
    with pytest.raises(SceneError, match=r"--threads.*between 1 and"):
        threads.requested(threads.available() + 1)
    with pytest.raises(SceneError, match=r"--threads.*whole number"):
        threads.requested("two")
    monkeypatch.setenv(threads.ENV, "0")
    with pytest.raises(SceneError, match=r"IMPACTDEM_THREADS.*between 1 and"):
        threads.requested()
    monkeypatch.setenv(threads.ENV, "1")
    assert threads.requested() == 1


def test_cli_threads_option(tmp_path, monkeypatch):
    """``impactdem run --threads N``: N = 1 runs (the serial step); N beyond what numba may
    start exits 2 naming --threads; a bad IMPACTDEM_THREADS exits 2 naming the variable; the
    scene key ``threads`` is checked the same way and overrides the variable, not the option."""
    import numba
    from click.testing import CliRunner

    from impactdem.cli import main

    before = numba.get_num_threads()
    scene = ROOT / "examples" / "plane_strain_wave.toml"
    try:
        r = CliRunner().invoke(main, ["run", str(scene), "-o", str(tmp_path / "a.nc"),
                                      "--threads", "1", "--set", "time.end=2e-7"])
        assert r.exit_code == 0, r.output
        assert numba.get_num_threads() == 1
        bad = str(threads.available() + 1)
        r = CliRunner().invoke(main, ["run", str(scene), "-o", str(tmp_path / "b.nc"),
                                      "--threads", bad])
        assert r.exit_code == 2 and "--threads" in r.output and "between 1 and" in r.output
        monkeypatch.setenv(threads.ENV, "many")
        r = CliRunner().invoke(main, ["run", str(scene), "-o", str(tmp_path / "c.nc")])
        assert r.exit_code == 2 and "IMPACTDEM_THREADS" in r.output
        # the scene's top-level `threads` comes before the variable, --threads before both
        r = CliRunner().invoke(main, ["run", str(scene), "-o", str(tmp_path / "d.nc"),
                                      "--set", "threads=1", "--set", "time.end=2e-7"])
        assert r.exit_code == 0, r.output
        assert numba.get_num_threads() == 1
        r = CliRunner().invoke(main, ["run", str(scene), "-o", str(tmp_path / "e.nc"),
                                      "--set", "threads=0"])
        assert r.exit_code == 2 and "threads" in r.output and "between 1 and" in r.output
        r = CliRunner().invoke(main, ["run", str(scene), "-o", str(tmp_path / "f.nc"),
                                      "--set", "threads=0", "--threads", "1",
                                      "--set", "time.end=2e-7"])
        assert r.exit_code == 0, r.output
    finally:
        numba.set_num_threads(before)


def test_parallel_scatter_matches_the_serial_scatter(runs):
    """engine.parallel_scatter against models.links.scatter on the Taylor bar's least-squares
    operator with random dE/dF: bit-identical at 1 and 2 threads, and equal to the serial
    scatter to 1e-12 of the largest force (only the order between chunks differs)."""
    from impactdem.analysis import scenes  # noqa: F401 (plugins registered)
    from impactdem.models.links.scatter import scatter_dEdF

    assert np.array_equal(runs["scatter"]["p1"], runs["scatter"]["p2"])
    import tomllib

    from impactdem.config import scene_from_dict
    from impactdem.engine import Simulation
    from impactdem.plugins import get_plugins

    data = tomllib.loads((ROOT / "examples" / "taylor_bar.toml").read_text())
    data["lattice"]["elements_across"] = 8
    sim = Simulation(scene_from_dict(data, get_plugins().registry))
    a = sim.arrays
    T = np.random.default_rng(0).standard_normal((sim.lattice.n_elements, 2, 2))
    f = np.zeros_like(a["f"])
    scatter_dEdF(f, T, *(a[k] for k in ("strain.ptr", "strain.idx", "strain.grad",
                                          "strain.sign")))
    fp = np.array(runs["scatter"]["p2"])
    assert np.abs(fp - f).max() <= 1e-12 * np.abs(f).max()
    assert np.abs(f).max() > 0


def test_cache_key_and_source_carry_the_parallel_setting():
    """The serial and the parallel step module of one scene are different files (the key hashes
    the parallel flag and the fastmath set); the serial one has no prange and no parallel flag,
    and imports the serial kernels, the parallel one their ``_parallel`` variants."""
    from impactdem.analysis import scenes
    from impactdem.engine import codegen

    sim = scenes.make(scenes.patch("mls-stress", 0.3, across=6, rows=3))
    serial = codegen.build(sim.kernels, sim.arg_names, parallel=False)
    par = codegen.build(sim.kernels, sim.arg_names, parallel=True)
    assert serial.__name__ != par.__name__
    s, p = serial.SOURCE_PATH.read_text(), par.SOURCE_PATH.read_text()
    assert "prange(" not in s and "parallel=True" not in s and "PARALLEL = False" in s
    assert "prange(" in p and "parallel=True" in p and "PARALLEL = True" in p
    assert "apply_gradient_parallel" in p and "j2_hencky_stress_parallel" in p
    assert "apply_gradient as k0" in s and "_parallel" not in s


def test_default_step_kind_follows_the_lattice_size(monkeypatch):
    """With no thread count asked for, only lattices of AUTO_MIN_ELEMENTS or more get the
    parallel step, and the run chooses its thread count; a count asked for always wins (and
    is kept for the whole run), and one thread is always serial."""
    monkeypatch.delenv(threads.ENV, raising=False)
    monkeypatch.setattr(threads, "_ASKED", False)
    monkeypatch.setattr(threads, "current", lambda: 2)
    monkeypatch.setattr(threads, "available", lambda: 2)
    big, small = threads.AUTO_MIN_ELEMENTS, threads.AUTO_MIN_ELEMENTS - 1
    assert not threads.parallel_for(small) and threads.parallel_for(big)
    assert threads.chosen_by_run()
    monkeypatch.setattr(threads, "_ASKED", True)
    assert threads.parallel_for(small) and not threads.chosen_by_run()
    monkeypatch.setattr(threads, "current", lambda: 1)
    assert not threads.parallel_for(big)
