"""The link loop's unsigned indexing, its blockwise passes and the elastic law's layout (issue
12, sessions 18-19).

The engine's link loop (engine/codegen._link_loop) and the built-in 2D laws index their arrays
with unsigned copies of l, i, j, so that numba emits no negative-index wraparound per access.
Link indices are never negative, so this must change nothing: the step must move every element
bit for bit as the loop with numba's default signed indexing does (the loop of commit ec3d0eb),
in 2D and 3D, with the failure arrays (intact mask, force record, softening scale) and with a
law that scatters into element arrays itself (Mode H's dE/dF). The elastic law's table is
column-major: its link forces must still be those of the law evaluated in NumPy, to round-off.

A blockwise law (``Kernel.blockwise``: the elastic law since session 19) runs in three passes
over blocks of links (link vectors, the law over the block, the additions into f in link
order), and adds f[i] of a run of links with the same i in a register: that too must move
every element bit for bit as the per-link loop adding into f per link does, in the serial and
the parallel module, and a broken link it evaluates must leave no trace, even when
its evaluation divides by zero.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import attrs
import numpy as np
import pytest

from impactdem.bench import bench_simulation, import_source
from impactdem.config import scene_from_dict
from impactdem.engine import Simulation, codegen
from impactdem.plugins import get_plugins

ROOT = Path(__file__).resolve().parents[1]
LOOP = "for ul in range(np.uint64(start[c]), np.uint64(start[c + 1])):"


def _per_link(sim, parallel=False, hold=False) -> str:
    """The step of ``sim`` rendered with every link loop per link, each link adding into f
    itself unless ``hold`` (no blockwise passes, no f[i] held in a register over a run of
    links)."""
    kernels = [(p, attrs.evolve(k, blockwise=False)) for p, k in sim.kernels]
    return codegen.render(kernels, sim.arg_names, dim=sim.arrays["x"].shape[1],
                          parallel=parallel, hold=hold)


def _signed(src: str) -> str:
    """The rendered step with every link-loop access indexed by the signed l, i, j."""
    assert LOOP in src and "pass 2" not in src
    return (src.replace(LOOP, "for ul in range(start[c], start[c + 1]):")
            .replace("ui = np.uint64(i)", "ui = i").replace("uj = np.uint64(j)", "uj = j")
            .replace(codegen.NO_ELEMENT, "-1"))


def _scene(name: str, **edit) -> Simulation:
    data = tomllib.loads((ROOT / "examples" / f"{name}.toml").read_text())
    for key, val in edit.items():
        sec, k = key.split("__")
        data[sec][k] = val
    return Simulation(scene_from_dict(data, get_plugins().registry))


def _taylor():  # Mode H: a law that gathers F and adds into dE/dF (gather, scatter)
    sim = _scene("taylor_bar", lattice__elements_across=8)
    sim.advance(200, sim.dt)  # into the impact: plastic flow at the corner
    return sim


def _cohesive():  # elastic links, cohesive softening: intact, link_f, link_scale in the loop
    sim = _scene("cohesive_fracture_energy")
    sim.arrays["x"][:] = sim.arrays["X"] * 1.0015  # past the strength: links soften and break
    return sim


def _tension_3d():  # paper-3d springs, max-stress failure (3D loop: dz)
    sim = _scene("tension_failure_3d")
    sim.arrays["x"][:] = sim.arrays["X"] * 1.002
    return sim


def _elastic():  # the bench block, randomly strained
    return bench_simulation(3000)


@pytest.mark.parametrize("make", [_elastic, _taylor, _cohesive, _tension_3d],
                         ids=["elastic", "mode-h", "cohesive", "paper-3d"])
def test_unsigned_indexing_moves_the_elements_as_signed_indexing(make, tmp_path):
    sim = make()
    src = codegen.render(sim.kernels, sim.arg_names, dim=sim.arrays["x"].shape[1],
                         parallel=False)
    assert "pass 2" in src  # every law here runs blockwise: compared with the loop per link
    if make is _taylor:
        assert "g0, g1, g2, g3, = k" in src  # Mode H gathers F_i + F_j in pass 1
    mods = {"as is": import_source(src, tmp_path, f"link_u_{make.__name__}"),
            "signed": import_source(_signed(_per_link(sim)), tmp_path,
                                    f"link_s_{make.__name__}")}
    if make is _cohesive:
        assert {"intact", "link_f", "link_scale"} <= set(sim.arg_names)
    ends = {}
    for name, mod in mods.items():
        args = [a.copy() for a in sim.args()]
        t, taken, nb, _ = mod.run(30, sim.time, sim.dt, *args)
        ends[name] = (taken, nb, *args)
    a, b = ends["as is"], ends["signed"]
    assert a[:2] == b[:2]
    if make in (_cohesive, _tension_3d):
        assert a[1] > 0, "the failure scene must break links within the steps compared"
    for name, x, y in zip(sim.arg_names, a[2:], b[2:], strict=True):
        assert np.array_equal(x, y, equal_nan=True), name


def test_elastic_forces_match_the_law_in_numpy():
    """Link forces of the engine's elastic loop (column-major table) against the law of
    docs/theory.md §2 evaluated in NumPy. Tolerance: 32 eps per link of k_n L0 summed over the
    element's links, the round-off scale of a link force (the stretch d - L0 cancels, so its
    error is eps L0, not eps (d - L0); NumPy orders the dozen operations its own way)."""
    sim = bench_simulation(3000)
    a = sim.arrays
    table = a["link_law.table"]
    assert table.flags.f_contiguous and not table.flags.c_contiguous
    loop, names = sim.link_loop()
    f = a["f"]
    f[:] = 0.0
    e = loop(*(a[n] for n in names))
    x, X, links = a["x"], a["X"], a["links"]
    i, j = links[:, 0], links[:, 1]
    dx, dX = x[j] - x[i], X[j] - X[i]
    d = np.linalg.norm(dx, axis=1)
    kn, ks, L0, s0 = table[:, 0], table[:, 1], table[:, 2], table[:, 3:5]
    us = np.sum((dx - dX) * s0, axis=1)
    fl = (kn * (d - L0) / d)[:, None] * dx + (ks * us)[:, None] * s0
    ref = np.zeros_like(f)
    np.add.at(ref, i, fl)
    np.add.at(ref, j, -fl)
    scale = np.zeros(len(f))
    np.add.at(scale, i, kn * L0)
    np.add.at(scale, j, kn * L0)
    eps = np.finfo(float).eps
    assert np.all(np.abs(f - ref) <= 32 * eps * scale[:, None])
    e_ref = 0.5 * np.sum(kn * (d - L0) ** 2 + ks * us ** 2)
    assert e == pytest.approx(e_ref, rel=1e-12)  # a sum of positive terms: relative round-off


@pytest.mark.parametrize("parallel", [False, True], ids=["serial", "parallel"])
def test_blockwise_passes_drop_a_broken_link_that_divides_by_zero(parallel, tmp_path):
    """Cohesive elastic links (intact mask, force record, softening scale): link 0 broken and
    its two elements made to coincide, so pass 2 evaluates 0/0 for it. The blockwise step must
    still equal the per-link step (which skips link 0 before its law) bit for bit, and stay
    finite, over 30 steps."""
    sim = _scene("cohesive_fracture_energy")
    a = sim.arrays
    a["x"][:] = a["X"] * 1.0015
    i, j = a["links"][0]
    a["intact"][0] = 0
    a["x"][j] = a["x"][i]
    src = codegen.render(sim.kernels, sim.arg_names, dim=2, parallel=parallel)
    assert "pass 2" in src
    tag = "par" if parallel else "ser"
    mods = {"blockwise": import_source(src, tmp_path, f"link_b_{tag}"),
            "per link": import_source(_per_link(sim, parallel), tmp_path, f"link_p_{tag}")}
    ends = {}
    for name, mod in mods.items():
        args = [x.copy() for x in sim.args()]
        out = mod.run(30, sim.time, sim.dt, *args)
        ends[name] = (out[1:3], args)
    (ra, a_end), (rb, b_end) = ends["blockwise"], ends["per link"]
    assert ra == rb
    for name, x, y in zip(sim.arg_names, a_end, b_end, strict=True):
        assert np.array_equal(x, y, equal_nan=True), name
    assert np.all(np.isfinite(a_end[sim.arg_names.index("x")]))


def test_a_blockwise_law_cannot_take_the_energy_row():
    """A blockwise body writes nothing (its broken links are evaluated too), so the code
    generator refuses one that asks for the energy row, naming the kernel."""
    sim = _cohesive()
    kernels = [(p, attrs.evolve(k, args=(*k.args, "energy")) if k.blockwise else k)
               for p, k in sim.kernels]
    with pytest.raises(ValueError, match="elastic_link.*blockwise"):
        codegen.render(kernels, sim.arg_names, dim=2)

