"""Material contract (placeholder until the material contract of the plugin issue lands)."""

from __future__ import annotations

from . import simple_contract

problems = simple_contract(
    ("density", "mass density [kg/m^3]"),
    ("youngs_modulus", "Young's modulus [Pa]"),
    ("poisson_ratio", "Poisson's ratio"),
    ("p_wave_speed", "property: P-wave speed [m/s] (time-step estimate)"),
    ("shear_modulus", "property: shear modulus [Pa]"),
)
