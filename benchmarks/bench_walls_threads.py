"""The parallel step with and without its one-thread passes over every element (issue 12:
2-thread speed-up >= 1.7 on the Taylor bar at K = 24; every hot kernel on all cores).

Until session 20 two passes of the parallel step ran on the main thread alone over all elements:
the wall kernel (it reads x and F of every element to find the few at the wall) and the link
loop's zeroing of dE/dF. Each reads or writes the other thread's half of the arrays, which that
thread has just written and writes again in the next phase, so the lines cross between the
host's two CPUs (160 ns apart) every step. Now the wall finds its elements on the threads
(models/wall_candidates.py) and the zeroing is a ``prange`` loop. This script renders the step
as the engine does and, from the same source, the two passes as they were (the serial wall
kernel's import, ``.fill(0.0)``), and times them in one process on the same arrays: the serial
module, each variant at 1 and 2 threads, samples of ``--steps`` steps interleaved ``--repeat``
times, the state restored before each; printed: minimum and median ns per element-step and the
2-thread speed-up against the serial module. The Taylor bar of examples/taylor_bar.toml at each
``--across``, 3 us into the impact (``bench.plastic_taylor``); with ``--scene ring`` the
elastic rod of examples/elastic_impact.toml, whose hoop terms and their scatter ran on the main
thread until session 20 as well (now ``hoop_forces_parallel``); with ``--scene quarter`` the 3D
quarter bar of examples/quarter_bar_3d.toml (its strain gather, J2 update and stress scatter,
now ``apply_gradient3_parallel``, ``j2_hencky_stress3_parallel``,
``element_stress_forces3_parallel``). With ``--scene crush`` a plane-strain block squeezed 1 %
(``bench.crushed_block``: every link broken in compression, the fragments sliding apart
through the ``coulomb`` contact law), whose contact pairs ran on the main thread until session
21 (now ``spring_dashpot_coulomb_parallel``, in the colours of the pair schedule), as did its
failure checks (now ``virial_stress_parallel``, ``element_stress_check_parallel``). With
``--scene pcff`` the alumina cylinder of examples/alumina_pcff.toml at a section radius of
40 um (4,518 rings; ``--across`` not used), 3 us into the loading: its failure checks and the
controller's relaxation damping (``relaxation_damping_parallel``) ran on the main thread until
session 21.

    NUMBA_NUM_THREADS=2 python benchmarks/bench_walls_threads.py [--across 16 24 32] [--repeat 40]
    NUMBA_NUM_THREADS=2 python benchmarks/bench_walls_threads.py --scene ring --across 24
    NUMBA_NUM_THREADS=2 python benchmarks/bench_walls_threads.py --scene quarter --across 12
    NUMBA_NUM_THREADS=2 python benchmarks/bench_walls_threads.py --scene crush --across 120
    NUMBA_NUM_THREADS=2 python benchmarks/bench_walls_threads.py --scene pcff
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numba
import numpy as np

from impactdem.bench import crushed_block, example_after, import_source
from impactdem.engine import codegen

ZERO = "link_law__dEdF"
NEW_ZERO = f"    for e in prange({ZERO}.shape[0]):\n        {ZERO}[e, ...] = 0.0\n"
OLD_ZERO = f"    {ZERO}.fill(0.0)\n"
NEW_WALL, OLD_WALL = "wall_forces_deformed_parallel as", "wall_forces_deformed as"
NEW_HOOP, OLD_HOOP = "hoop_forces_parallel as", "hoop_forces as"
NEW_WALL3, OLD_WALL3 = "wall_forces_deformed3_parallel as", "wall_forces_deformed3 as"
NEW_STRESS3, OLD_STRESS3 = "element_stress_forces3_parallel as", "element_stress_forces3 as"
NEW_GRAD3, OLD_GRAD3 = "apply_gradient3_parallel as", "apply_gradient3 as"
NEW_J23, OLD_J23 = "j2_hencky_stress3_parallel as", "j2_hencky_stress3 as"
NEW_CONTACT, OLD_CONTACT = "spring_dashpot_coulomb_parallel as", "spring_dashpot_coulomb as"
NEW_VIRIAL, OLD_VIRIAL = "virial_stress_parallel as", "virial_stress as"
NEW_CHECK, OLD_CHECK = "element_stress_check_parallel as", "element_stress_check as"
NEW_DAMP, OLD_DAMP = "relaxation_damping_parallel as", "relaxation_damping as"
EXAMPLES = {"taylor": "taylor_bar", "ring": "elastic_impact", "quarter": "quarter_bar_3d",
            "crush": None, "pcff": "alumina_pcff"}
#: section radius of the PCFF cylinder [m] (4,518 rings; --across is not used for it)
PCFF_SECTION_RADIUS = 40e-6


def _swap(source: str, *pairs) -> str:
    for new, old in pairs:
        if new not in source:
            raise SystemExit(f"the parallel step has no {new!r}: update this script")
        source = source.replace(new, old)
    return source


def variants(scene: str, source: str) -> dict[str, str]:
    """The step as the engine renders it and with its passes as they were before session 20."""
    wall, zero, hoop = (NEW_WALL, OLD_WALL), (NEW_ZERO, OLD_ZERO), (NEW_HOOP, OLD_HOOP)
    if scene == "taylor":
        return {"engine": source, "serial wall": _swap(source, wall),
                "serial zeroing": _swap(source, zero),
                "both serial (session 19)": _swap(source, wall, zero)}
    if scene == "ring":
        return {"engine": source, "serial hoop": _swap(source, hoop),
                "hoop, wall serial (s. 19)": _swap(source, hoop, wall)}
    contact = (NEW_CONTACT, OLD_CONTACT)
    checks = (NEW_VIRIAL, OLD_VIRIAL), (NEW_CHECK, OLD_CHECK)
    if scene == "crush":
        return {"engine": source, "serial contact": _swap(source, contact),
                "serial failure checks": _swap(source, *checks),
                "all serial (session 20)": _swap(source, contact, *checks)}
    if scene == "pcff":
        damp = (NEW_DAMP, OLD_DAMP)
        return {"engine": source, "serial failure checks": _swap(source, *checks),
                "serial damping": _swap(source, damp),
                "all serial (session 20)": _swap(source, contact, damp, *checks)}
    stress3, wall3 = (NEW_STRESS3, OLD_STRESS3), (NEW_WALL3, OLD_WALL3)
    grad3, j23 = (NEW_GRAD3, OLD_GRAD3), (NEW_J23, OLD_J23)
    return {"engine": source, "serial gradient, J2": _swap(source, grad3, j23),
            "serial stress scatter": _swap(source, stress3),
            "all serial (session 19)": _swap(source, grad3, j23, stress3, wall3, zero)}


def pcff_after(after_s: float):
    """examples/alumina_pcff.toml at PCFF_SECTION_RADIUS, stepped ``after_s`` [s] (the platen
    at speed, damping on, nothing broken yet)."""
    import tomllib
    from pathlib import Path

    from impactdem.config import scene_from_dict
    from impactdem.engine import Simulation
    from impactdem.plugins import get_plugins

    path = Path(__file__).resolve().parents[1] / "examples" / "alumina_pcff.toml"
    data = tomllib.loads(path.read_text())
    data["lattice"]["section_radius"] = PCFF_SECTION_RADIUS
    sim = Simulation(scene_from_dict(data, get_plugins().registry))
    sim.advance(max(1, round(after_s / sim.dt)), sim.dt)
    return sim


def measure(scene: str, across: int, repeat: int, steps: int) -> None:
    if scene == "crush":
        sim = crushed_block(across)
    elif scene == "pcff":
        sim = pcff_after(3e-6)
    else:
        sim = example_after(EXAMPLES[scene], across, 3e-6)
    a, n = sim.arrays, sim.lattice.n_elements
    snapshot = {k: v.copy() for k, v in a.items() if isinstance(v, np.ndarray)}

    def restore():
        for k, v in snapshot.items():
            a[k][...] = v

    dim = a["x"].shape[1]
    source = codegen.render(sim.kernels, sim.arg_names, dim=dim, parallel=True)
    with tempfile.TemporaryDirectory() as tmp:
        mods = {name: import_source(src, tmp, f"impactdem_step_walls_{i}")
                for i, (name, src) in enumerate(variants(scene, source).items())}
        mods["serial module"] = codegen.build(sim.kernels, sim.arg_names, dim=dim,
                                             parallel=False)
        configs = [("serial module", 1)] + [(m, t) for m in mods if m != "serial module"
                                            for t in (1, 2)]
        args = sim.args()

        def step(name, threads):
            numba.set_num_threads(threads)
            mods[name].run(steps, sim.time, sim.dt, *args)

        x_end = {}
        for c in configs:  # compile, warm, and the positions after --steps steps
            restore()
            step(*c)
            x_end[c] = a["x"].copy()
        same = all(np.array_equal(x_end[c], x_end[("engine", 2)]) for c in configs
                   if c[0] != "serial module")
        samples = {c: [] for c in configs}
        for _ in range(repeat):
            for c in configs:
                restore()
                t0 = time.perf_counter()
                step(*c)
                samples[c].append((time.perf_counter() - t0) / steps / n)
        restore()
    title = {"taylor": "Taylor bar", "ring": "elastic ring rod (elastic_impact)",
             "quarter": "3D quarter Taylor bar (quarter_bar_3d)",
             "crush": "crushed block (contact pairs)",
             "pcff": f"alumina PCFF, R = {PCFF_SECTION_RADIUS * 1e6:.0f} um"}[scene]
    print(f"{title} K = {across} ({n} elements), {steps} steps per sample, {repeat} samples; "
          f"every parallel variant at 1 and 2 threads moves the elements bit for bit alike: "
          f"{same}")
    s1 = np.array(samples[("serial module", 1)])
    for c in configs:
        s = np.array(samples[c])
        print(f"  {c[0]:26s} {c[1]} thread(s): min {1e9 * s.min():6.1f}  median "
              f"{1e9 * np.median(s):6.1f} ns per element-step; against the serial module: "
              f"{s1.min() / s.min():.2f} (minima), {np.median(s1 / s):.2f} (paired median)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", choices=tuple(EXAMPLES), default="taylor")
    ap.add_argument("--across", type=int, nargs="+", default=[24])
    ap.add_argument("--repeat", type=int, default=40)
    ap.add_argument("--steps", type=int, default=20)
    opt = ap.parse_args()
    if numba.config.NUMBA_NUM_THREADS < 2:
        raise SystemExit("run with NUMBA_NUM_THREADS=2 (or unset) to compare 1 and 2 threads")
    print(f"load average before: {os.getloadavg()}")
    for across in opt.across:
        measure(opt.scene, across, opt.repeat, opt.steps)
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
