"""Trusted-method reference solvers used to validate the DEM engine."""

from .fe_axisym import FEConfig, FEResult, JohnsonCookLaw, build_mesh, lumped_mass, run_taylor_fe

__all__ = ["FEConfig", "FEResult", "JohnsonCookLaw", "build_mesh", "lumped_mass",
           "run_taylor_fe"]
