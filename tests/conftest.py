"""Shared test configuration: hypothesis profiles (no deadline: first calls compile numba kernels;
derandomized in CI) and small scene builders used by the foundation / CLI / plugin tests."""

from __future__ import annotations

import copy
import os

import pytest
from hypothesis import settings

# CI runs a fixed (derandomized) set of examples, so a red CI is a regression and not a new
# random draw; IMPACTDEM_HYPOTHESIS=explore draws fresh examples every run (do this by hand).
settings.register_profile("impactdem", deadline=None, max_examples=25, derandomize=True)
settings.register_profile("explore", deadline=None, max_examples=25)
settings.load_profile("explore" if os.environ.get("IMPACTDEM_HYPOTHESIS") == "explore"
                      else "impactdem")

E_STEEL, RHO_STEEL = 200e9, 8000.0


def _commensurate(along: float, across: float, columns: int) -> float:
    """``along`` rounded to a whole number of 2R steps of the lattice with ``columns`` across, so
    the hexagonal lattice is exactly regular (every link 2R) whether or not the lattice stretches
    itself to fit the body length (the physics tests need the regular lattice)."""
    two_r = 2.0 * across / (columns * 3.0 ** 0.5)
    return two_r * max(1, round(along / two_r))


def _material(nu: float = 0.2) -> dict:
    return {"model": "elastic", "density": RHO_STEEL, "youngs_modulus": E_STEEL,
            "poisson_ratio": nu}


@pytest.fixture(scope="session")
def commensurate():
    return _commensurate


@pytest.fixture(scope="session")
def registry():
    from impactdem.plugins import get_plugins

    return get_plugins().registry


@pytest.fixture
def rectangle_scene():
    """Factory: plane-strain rectangle scene dict (free, at rest) with overrides merged in."""

    def make(nu=0.2, width=10e-3, height=10e-3, across=10, **extra):
        d = {"body": {"shape": "rectangle", "width": width,
                      "height": _commensurate(height, width, across)},
             "lattice": {"elements_across": across}, "material": _material(nu),
             "time": {"end": 1e-6}}
        d.update(copy.deepcopy(extra))
        return d

    return make


@pytest.fixture
def cylinder_scene():
    """Factory: axisymmetric cylinder scene dict (free, at rest) with overrides merged in."""

    def make(nu=0.2, radius=2e-3, length=4e-3, across=6, **extra):
        d = {"body": {"shape": "cylinder", "radius": radius,
                      "length": _commensurate(length, radius, across)},
             "lattice": {"elements_across": across}, "material": _material(nu),
             "strain_recovery": {"model": "least-squares"}, "time": {"end": 1e-6}}
        d.update(copy.deepcopy(extra))
        return d

    return make


def _link_virial(kernel, x, X, links, table, elements, cell_area):
    """Mean virial stress (1/(2 A_cell)) sum_j f_ij (x) d_ij over ``elements`` [Pa * thickness].

    Per-link forces come from the link-law kernel itself, evaluated one link at a time; the
    kernel must have the signature ``kernel(x, X, f, links, table)`` (one table row per link).
    """
    import numpy as np

    sig = np.zeros((x.shape[0], 2, 2))
    f = np.zeros_like(x)
    for k in range(links.shape[0]):
        f[:] = 0.0
        kernel(x, X, f, links[k:k + 1], table[k:k + 1])
        i, j = links[k]
        d = x[j] - x[i]
        sig[i] += np.outer(f[i], d)
        sig[j] += np.outer(f[j], -d)
    return sig[elements].mean(axis=0) / (2.0 * cell_area)


@pytest.fixture
def link_virial():
    return _link_virial
