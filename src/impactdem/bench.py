"""``impactdem bench``: the elastic link kernel against the memory bandwidth of this machine.

The link kernel is a serial numba loop that streams the link list and the link table and gathers
element positions/forces, so its ceiling is memory bandwidth. It is timed on a plane-strain
hexagonal lattice with ~``n_links`` links (best of ``repeat``) beside a STREAM triad
(a[:] = b + s c, numba loop, arrays far larger than the caches) measured in the same process; the
ratio turns the link rate into an effective number of bytes moved per link update. A full step
(``module.run`` of a Simulation: two half kicks, drift, forces) is timed per element-step.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numba import njit

#: Required link-update rate of the elastic kernel [1/s] (a prototype reached 7.7e7).
FLOOR = 5e7
#: Bytes an elastic link update must move if nothing is reused from cache: links 2 x int64 and
#: the table's 7 x f8 (k_n, k_s, L0, s0, X0) streamed (72 B), plus x (read) and f (read + write)
#: of its elements, 48 B per element shared by ~3 links (16 B). (Before session 19 the law read
#: 5 columns and gathered X: 56 + 64/3 = 77 B, the yardstick of the earlier measurements.)
BYTES_PER_LINK = 72 + 48 / 3


@njit(cache=True)
def _triad(a, b, c, s):
    for i in range(a.shape[0]):
        a[i] = b[i] + s * c[i]


def stream_triad(n: int = 1 << 23, repeat: int = 5) -> float:
    """Best-of-``repeat`` triad bandwidth [B/s], counting 24 B per element (STREAM convention)."""
    a, b, c = np.zeros(n), np.random.default_rng(0).random(n), np.random.default_rng(1).random(n)
    _triad(a, b, c, 3.0)
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        _triad(a, b, c, 3.0)
        best = min(best, time.perf_counter() - t0)
    return 24.0 * n / best


def best_seconds(fn, repeat: int, min_time: float = 0.05) -> float:
    """Best seconds per call of ``fn`` over ``repeat`` samples, each lasting at least
    ``min_time`` [s] (after two warm-up calls); the benchmarks share it."""
    fn()
    t0 = time.perf_counter()
    fn()
    calls = max(1, int(min_time / max(time.perf_counter() - t0, 1e-9)))
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, (time.perf_counter() - t0) / calls)
    return best


def cpu_seconds_per_step(module, args, t: float, dt: float, steps: int) -> float:
    """CPU seconds per step of a step module's ``run`` from the state ``args`` (after two
    warm-up steps): time.process_time, which the wait for a core on a shared machine does not
    inflate. The Mode H benchmarks interleave their variants with it."""
    module.run(2, t, dt, *args)
    t0 = time.process_time()
    module.run(steps, t, dt, *args)
    return (time.process_time() - t0) / steps


def plastic_taylor(across: int, after_s: float = 3e-6):
    """The default Taylor bar (examples/taylor_bar.toml) at ``across`` columns, stepped
    ``after_s`` [s] into the impact (plastic flow at the corner): the state the step-cost
    benchmarks time."""
    return example_after("taylor_bar", across, after_s)


def example_after(example: str, across: int, after_s: float):
    """examples/``example``.toml at ``across`` columns, stepped ``after_s`` [s]."""
    import tomllib
    from pathlib import Path

    from .config import scene_from_dict
    from .engine import Simulation
    from .plugins import get_plugins

    root = Path(__file__).resolve().parents[2]
    data = tomllib.loads((root / "examples" / f"{example}.toml").read_text())
    data["lattice"]["elements_across"] = across
    sim = Simulation(scene_from_dict(data, get_plugins().registry))
    sim.advance(max(1, round(after_s / sim.dt)), sim.dt)
    return sim


def import_source(source: str, directory, stem: str):
    """Write ``source`` to ``directory/stem.py`` and import it (a throw-away variant of a step
    module, for a benchmark that times it beside the engine's)."""
    import importlib.util
    from pathlib import Path

    path = Path(directory) / f"{stem}.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location(stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def bench_simulation(n_links: int):
    """A free plane-strain square block with ~``n_links`` links, slightly strained at random."""
    from .config import scene_from_dict
    from .engine import Simulation
    from .plugins import get_plugins

    across = max(2, round(math.sqrt(n_links / 3.0 * 2.0 / math.sqrt(3.0))))
    scene = {"body": {"shape": "rectangle", "width": 0.1, "height": 0.1},
             "lattice": {"elements_across": across},
             "link_law": {"model": "elastic"},
             "material": {"model": "elastic", "density": 7800.0, "youngs_modulus": 200e9,
                          "poisson_ratio": 0.2},
             "time": {"end": 1e-6}}
    sim = Simulation(scene_from_dict(scene, get_plugins().registry))
    a = sim.arrays
    rng = np.random.default_rng(0)
    a["x"][:] = a["X"] + 1e-4 * sim.lattice.section_radius * rng.standard_normal(a["X"].shape)
    return sim


def crushed_block(across: int = 60, steps: int = 60):
    """A plane-strain block 30 mm square at ``across`` columns, squeezed 1 % at t = 0 and
    stepped ``steps`` steps: its links break in compression at once and the fragments push
    apart and slide through the ``coulomb`` contact law (friction 0.3). A scene whose step is
    its contact pairs (tests/test_threads.py, benchmarks/bench_walls_threads.py)."""
    from .config import scene_from_dict
    from .engine import Simulation
    from .plugins import get_plugins

    scene = {"body": {"shape": "rectangle", "width": 0.03, "height": 0.03},
             "lattice": {"elements_across": across}, "link_law": {"model": "elastic"},
             "material": {"model": "elastic", "density": 7800.0, "youngs_modulus": 200e9,
                          "poisson_ratio": 0.2},
             "failure": {"model": "max-stress", "tensile_strength": 100e6,
                         "compressive_strength": 1e9},
             "contact": {"model": "coulomb", "friction": 0.3},
             "time": {"end": 1e-6}}
    sim = Simulation(scene_from_dict(scene, get_plugins().registry))
    sim.arrays["x"][:] = sim.arrays["X"] * 0.99
    if steps:
        sim.advance(steps, sim.dt)
    return sim


def run_benchmarks(n_links: int = 100_000, repeat: int = 5, echo=print) -> dict:
    """Time the elastic link kernel and a full step; print them beside the triad bandwidth."""
    sim = bench_simulation(n_links)
    a = sim.arrays
    from .engine.schedule import link_schedule

    loop, names = sim.link_loop()  # the engine-written loop around the elastic link body
    # the loop as the step calls it: the link schedule computed once (per chunk of up to 200
    # steps in the step); link_loop() itself recomputes it, 4.3 ns per link at 1e6 links
    inner = getattr(sim.module, f"_{loop.__name__}")
    loop_args = [a[k] for k in names] + [link_schedule(a["links"])]
    nl, ne = a["links"].shape[0], a["x"].shape[0]
    t_link = best_seconds(lambda: inner(*loop_args), repeat)
    rate = nl / t_link
    bw = stream_triad(repeat=repeat)
    steps = 20
    args = sim.args()
    t_step = best_seconds(lambda: sim.module.run(steps, 0.0, sim.dt, *args), repeat)
    step_rate = steps * ne / t_step
    out = {"links": nl, "elements": ne, "link_updates_per_s": rate, "triad_bytes_per_s": bw,
           "bytes_per_link_update": bw / rate, "bandwidth_bound_fraction":
               rate * BYTES_PER_LINK / bw, "element_steps_per_s": step_rate,
           "floor_link_updates_per_s": FLOOR, "floor_met": rate >= FLOOR}
    import numba

    kind = "parallel" if getattr(sim.module, "PARALLEL", False) else "serial"
    echo(f"lattice: {ne} elements, {nl} links (plane strain, {numba.get_num_threads()} "
         f"thread(s), {kind} step module; the triad runs on one thread)")
    echo(f"elastic link kernel: {rate:.3g} link-updates/s (best of {repeat}; "
         f"{1e9 * t_link / nl:.3g} ns/link)")
    echo(f"STREAM triad:        {bw / 1e9:.3g} GB/s")
    echo(f"ratio:               {bw / rate:.3g} B moved per link update at triad bandwidth "
         f"(estimate if nothing is reused from cache: {BYTES_PER_LINK:.0f} B, i.e. "
         f"{100 * out['bandwidth_bound_fraction']:.0f} % of the bandwidth bound)")
    echo(f"full step:           {step_rate:.3g} element-steps/s "
         f"({1e9 / step_rate:.3g} ns/element-step, {steps} steps per call)")
    echo(f"floor {FLOOR:.2g} link-updates/s: {'met' if out['floor_met'] else 'NOT MET'}")
    return out
