"""The generated step module: only the chosen models, and a cache key that sees every source."""

from impactdem.analysis import scenes
from impactdem.engine import codegen


def _source(sim) -> str:
    return sim.module.SOURCE_PATH.read_text()


def test_step_contains_only_the_models_the_scene_uses():
    """A plane-strain elastic patch without boundary conditions imports the link kernel and
    nothing else (no strain recovery, no stress update, no wall, no constraint): a scene pays
    only for the model kinds it names. Adding a wall adds exactly the wall kernel."""
    sim = scenes.make(scenes.patch("elastic", 0.2, across=4, rows=2))
    src = _source(sim)
    assert "elastic_link" in src and "def link_loop" in src
    for absent in ("apply_gradient", "hoop_forces", "j2_hencky_stress", "wall_forces",
                   "constrain_velocity"):
        assert absent not in src
    assert set(sim.arrays) >= {"x", "v", "f", "link_law.table"}
    assert "F" not in sim.arrays and "P" not in sim.arrays
    data = scenes.patch("elastic", 0.2, across=4, rows=2)
    data["boundary"] = [{"model": "rigid-wall", "axis": "y", "position": 0.0}]
    src2 = _source(scenes.make(data))
    assert "wall_forces" in src2 and "constrain_velocity" not in src2


def test_cache_key_covers_helper_modules():
    """numba's own cache only watches a function's file; the generated module's hash must change
    when a jitted helper in another module changes (mls-stress calls scatter_dEdF)."""
    deps = codegen.jit_dependencies(["impactdem.models.links.mls_stress"])
    assert "impactdem.models.links.scatter" in deps
    sim = scenes.make(scenes.patch("mls-stress", 0.3, across=4, rows=2))
    key0 = sim.module.__name__
    original = codegen._module_source

    def edited(name):
        text = original(name)
        return text + "\n# edited" if name == "impactdem.models.links.scatter" else text

    codegen._module_source = edited
    try:
        module = codegen.build(sim.kernels, sim.arg_names)
    finally:
        codegen._module_source = original
    assert module.__name__ != key0
