"""The step is compiled by a child process, so the first run of a scene steps exactly as every later
run (engine/compile_child.py; docs/performance.md, "The same machine code in every run")."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from impactdem.engine import compile_child

ROOT = Path(__file__).resolve().parents[1]

# the Taylor bar at K = 8 (the scene where an in-process compile and a cache load were measured
# to round apart: 2.6e-26 N in the forces after one step), 60 steps from the start of the impact
SCRIPT = textwrap.dedent("""
    import sys, tomllib
    import numpy as np
    from impactdem.config import scene_from_dict
    from impactdem.engine import Simulation, compile_child
    from impactdem.plugins import get_plugins
    data = tomllib.loads(open(sys.argv[2]).read())
    data["lattice"]["elements_across"] = 8
    import warnings
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sim = Simulation(scene_from_dict(data, get_plugins().registry))
        sim.advance(60, sim.dt)
    np.savez(sys.argv[1], x=sim.arrays["x"], v=sim.arrays["v"], f=sim.arrays["f"])
    print("CHILDREN", compile_child.started)
    print("WARNED", "|".join(str(w.message) for w in caught))
""")


def _run(tmp_path, out, **env_extra):
    # a fresh step-module directory: the step (and only the step) is not in numba's cache yet
    env = dict(os.environ, IMPACTDEM_CACHE_DIR=str(tmp_path / "steps"), NUMBA_NUM_THREADS="1")
    env.pop(compile_child.ENV_IN_PROCESS, None)
    env.update(env_extra)
    r = subprocess.run([sys.executable, "-c", SCRIPT, str(out), str(ROOT / "examples" /
                        "taylor_bar.toml")], env=env, capture_output=True, text=True,
                       check=True)
    lines = dict(line.split(" ", 1) for line in r.stdout.splitlines()
                 if line.startswith(("CHILDREN ", "WARNED ")))
    return int(lines["CHILDREN"]), lines.get("WARNED", ""), np.load(out)


def test_first_run_steps_exactly_as_a_later_run(tmp_path):
    """Empty caches: the first process has the child compile the step and loads it; the second
    finds it cached and starts no child. Positions, velocities and forces after 60 steps must
    be equal bit for bit (before the child, the first run differed by round-off)."""
    n1, warned1, first = _run(tmp_path, tmp_path / "first.npz")
    n2, warned2, later = _run(tmp_path, tmp_path / "later.npz")
    assert (n1, n2) == (1, 0), "the first run compiles in the child, the later one loads"
    assert "compiled in this process" not in warned1 + warned2
    for k in ("x", "v", "f"):
        assert np.array_equal(first[k], later[k]), k


def test_switched_off_the_step_compiles_in_process_and_says_so(tmp_path):
    n, warned, _ = _run(tmp_path, tmp_path / "off.npz", **{compile_child.ENV_IN_PROCESS: "1"})
    assert n == 0
    assert compile_child.ENV_IN_PROCESS in warned


def test_a_child_that_cannot_import_the_module_leaves_the_compile_to_the_parent(tmp_path):
    """A request the child cannot serve (here: a module file that does not exist) is answered
    with an error, not a hang, and the child stays usable."""
    child = compile_child._Child()
    try:
        reply = child.ask({"path": str(tmp_path / "missing.py"), "name": "impactdem_missing",
                           "entry": "run", "arrays": []})
        assert reply["ok"] is False and "missing.py" in reply["error"]
        again = child.ask({"path": str(tmp_path / "missing.py"), "name": "impactdem_missing",
                           "entry": "run", "arrays": []})
        assert again["ok"] is False
    finally:
        child.close()


def test_signatures_follow_the_arguments():
    a = np.zeros((3, 2))
    b = np.zeros(4, dtype=np.int64)
    b.flags.writeable = False
    sig = compile_child.signature(compile_child.arg_spec([7, 0.5, np.float64(1.0), a, b]))
    assert [str(t) for t in sig[:3]] == ["int64", "float64", "float64"]
    assert sig[3].ndim == 2 and sig[3].dtype.name == "float64" and sig[3].mutable
    assert sig[4].dtype.name == "int64" and not sig[4].mutable
    with pytest.raises(TypeError, match="arrays and numbers"):
        compile_child.arg_spec(["x"])


def test_only_what_is_called_is_compiled(tmp_path):
    """A scene set up but never stepped does not compile ``run`` (in the child or anywhere)."""
    script = textwrap.dedent("""
        import sys, tomllib
        from impactdem.config import scene_from_dict
        from impactdem.engine import Simulation
        from impactdem.plugins import get_plugins
        data = tomllib.loads(open(sys.argv[1]).read())
        data["lattice"]["elements_across"] = 6
        sim = Simulation(scene_from_dict(data, get_plugins().registry))
        print("RUN", type(sim.module.run).__name__, len(sim.module.run.__wrapped__.overloads))
    """)
    env = dict(os.environ, IMPACTDEM_CACHE_DIR=str(tmp_path / "steps"), NUMBA_NUM_THREADS="1")
    env.pop(compile_child.ENV_IN_PROCESS, None)
    r = subprocess.run([sys.executable, "-c", script, str(ROOT / "examples" / "taylor_bar.toml")],
                       env=env, capture_output=True, text=True, check=True)
    assert "RUN function 0" in r.stdout  # still the first-call wrapper, nothing compiled
