"""docs/plugins.md's tutorial works as written: the one-file material ``ludwik`` (extracted from
the document) registers as a local plugin file, passes the material kit, and runs from a scene
(a coarse Taylor bar with the Ludwik law; plastic strain appears at the impact face)."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import pytest

from impactdem.analysis import scenes
from impactdem.config import scene_from_dict
from impactdem.engine import Simulation
from impactdem.plugins import Plugins
from impactdem.testing import checks_for

DOC = Path(__file__).resolve().parents[1] / "docs" / "plugins.md"
LUDWIK = {"model": "ludwik", "density": 8960.0, "youngs_modulus": 124e9, "poisson_ratio": 0.34,
          "A": 90e6, "B": 292e6, "n": 0.31}


@pytest.fixture(scope="module")
def ludwik_file(tmp_path_factory):
    code = re.search(r"```python\n# file: ludwik.py\n(.*?)```", DOC.read_text(), re.S).group(1)
    path = tmp_path_factory.mktemp("tutorial") / "ludwik.py"
    path.write_text(code)
    return path


def test_tutorial_material_passes_the_kit(ludwik_file):
    plugins = Plugins([ludwik_file], autoload=False)
    cls = plugins.registry.get("material", "ludwik").cls
    model = cls(**{k: v for k, v in LUDWIK.items() if k != "model"})
    names = []
    for check in checks_for(model, max_examples=5):
        check(model)
        names.append(check.name)
    assert names == ["contract", "elastic-exact", "objectivity", "yield-surface", "dissipation",
                     "rate-independent-limit"]


def test_tutorial_material_runs_from_a_scene(ludwik_file):
    data = {"body": {"shape": "cylinder", "radius": 3.2e-3, "length": 32.4e-3},
            "lattice": {"elements_across": 4}, "material": LUDWIK,
            "link_law": {"model": "mls-stress"}, "initial": {"velocity": [0.0, -227.0]},
            "boundary": [{"model": "rigid-wall", "axis": "z", "position": 0.0}],
            "time": {"end": 5e-6}, "output": {"frames": 1}, "plugins": [str(ludwik_file)]}
    plugins = Plugins([ludwik_file], autoload=False)
    sim = Simulation(scene_from_dict(data, plugins.registry), plugins)
    with warnings.catch_warnings():  # a local plugin file's step compiles in the child too
        warnings.simplefilter("error", RuntimeWarning)  # (engine/compile_child.py), no fallback
        s = sim.run()
    assert abs(s["energy_balance_error"]) < 0.01
    eps = sim.output_field("plastic_strain")
    z0 = sim.arrays["X"][:, 1]
    # the elastic precursor (c0 t = 19 mm at 5 us) has not reached the rear yet
    assert eps[z0 < 2e-3].max() > 0.1 and eps[z0 > 22e-3].max() == 0.0
    # the linear-hardening link laws refuse it with the tutorial law's reason
    with pytest.raises(Exception, match="Ludwik power-law hardening"):
        Simulation(scene_from_dict(dict(scenes.patch("paper", 0.2, across=4, rows=2),
                                        material=LUDWIK, plugins=[str(ludwik_file)]),
                                   plugins.registry), plugins)
