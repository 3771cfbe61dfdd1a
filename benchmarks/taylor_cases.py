"""Taylor-bar cases beyond copper, shared by the accuracy benchmarks (docs/validation.md §12).

Bilinear (J2, linear hardening) metals; the impacts have the copper bar's severity
rho V^2 / sigma_y ~ 1.15 unless named otherwise. Same geometry as examples/taylor_bar.toml
(R0 3.2 mm, L0 32.4 mm, 80 us). SI units.
"""

from __future__ import annotations

import time
import tomllib
from pathlib import Path

from impactdem.analysis.taylor_accuracy import fe_radius_at_height, taylor_observables
from impactdem.config import scene_from_dict
from impactdem.engine import Simulation
from impactdem.plugins import get_plugins
from impactdem.reference import FEConfig, run_taylor_fe

SCENE = Path(__file__).resolve().parents[1] / "examples" / "taylor_bar.toml"

#: name -> (material keys of examples/taylor_bar.toml, impact velocity [m/s])
CASES = {
    "copper-227": (dict(density=8930.0, youngs_modulus=117e9, poisson_ratio=0.35,
                        yield_stress=400e6, tangent_modulus=100e6), 227.0),
    "steel-342": (dict(density=7850.0, youngs_modulus=210e9, poisson_ratio=0.29,
                       yield_stress=800e6, tangent_modulus=2e9), 342.0),
    "aluminium-357": (dict(density=2700.0, youngs_modulus=70e9, poisson_ratio=0.33,
                           yield_stress=300e6, tangent_modulus=300e6), 357.0),
    "steel-250": (dict(density=7850.0, youngs_modulus=210e9, poisson_ratio=0.29,
                       yield_stress=800e6, tangent_modulus=2e9), 250.0),
    "copper-150": (dict(density=8930.0, youngs_modulus=117e9, poisson_ratio=0.35,
                        yield_stress=400e6, tangent_modulus=100e6), 150.0),
}


def run_dem(case: str, K: int, wall_offset: str = "deformed", frames: int = 4) -> dict:
    """One DEM run (default Mode H scene) of ``case`` at K columns across the radius; returns
    the observables of analysis.taylor_accuracy plus ``wall_s``, ``steps``, ``elements``."""
    mat, v = CASES[case]
    d = tomllib.loads(SCENE.read_text())
    d["material"].update(mat)
    d["initial"]["velocity"] = [0.0, -v]
    d["lattice"]["elements_across"] = K
    d["boundary"][0]["end_offset"] = wall_offset
    d["output"] = {"frames": frames}
    sim = Simulation(scene_from_dict(d, get_plugins().registry, source=str(SCENE)))
    t = time.perf_counter()
    s = sim.run()
    out = taylor_observables(sim)
    out.update(wall_s=time.perf_counter() - t, steps=s["steps"], elements=sim.lattice.n_elements)
    return out


def fe_config(case: str, n: int) -> FEConfig:
    """The reference FE of ``case`` on n x 10n quads."""
    mat, v = CASES[case]
    return FEConfig(velocity_m_s=v, n_radial=n, n_axial=10 * n, **mat)


def run_fe(case: str, n: int) -> dict:
    """One reference FE run; returns length_m (body), max_radius_m, gap_m, wall_s, steps."""
    t = time.perf_counter()
    r = run_taylor_fe(fe_config(case, n), n_frames=4)
    return {"length_m": r.length_m, "max_radius_m": r.max_radius_m, "gap_m": r.bottom_z_m,
            "radius_at_0p5mm_m": fe_radius_at_height(r, 0.5e-3),
            "wall_s": time.perf_counter() - t, "steps": r.n_steps, "elements": n * 10 * n}
