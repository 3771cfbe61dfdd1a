"""Small scene builders (plain dicts validated like a TOML file) for tests and validations."""

from __future__ import annotations

import copy

from ..config import scene_from_dict
from ..engine import Simulation
from ..plugins import get_plugins

ELASTIC = {"model": "elastic", "density": 1000.0, "youngs_modulus": 1.0e9}


def apply_overrides(data: dict, **overrides) -> dict:
    """``data`` with ``overrides`` set in place (``a__b`` for ``a.b``); returns ``data``."""
    for key, value in overrides.items():
        node = data
        parts = key.split("__")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = value
    return data


def make(data: dict, **overrides) -> Simulation:
    """A Simulation from a scene dict; ``overrides`` use ``a__b`` for ``a.b``."""
    data = apply_overrides(copy.deepcopy(data), **overrides)
    registry = get_plugins().registry
    return Simulation(scene_from_dict(data, registry, source="<analysis>"))


def link_law_table(link_law: str, alpha: float | None = None) -> dict:
    t = {"model": link_law}
    if alpha is not None and link_law == "mls-stress":
        t["alpha"] = alpha
    return t


def patch(link_law: str, nu: float, across: int = 10, rows: int = 5, *, strain=None,
          allow_unstable: bool = True, material=None, **extra) -> dict:
    """Free plane-strain rectangle of about ``across`` x ``2*rows`` elements (R = 1 mm)."""
    R = 1e-3
    data = {
        "name": "patch",
        "body": {"shape": "rectangle", "width": across * 3 ** 0.5 * R, "height": 2 * rows * R},
        "lattice": {"model": "hexagonal", "elements_across": across},
        "material": dict(material or ELASTIC, poisson_ratio=nu),
        "link_law": link_law_table(link_law),
        "time": {"end": 1e-6},
        "allow_unstable": allow_unstable,
        "output": {"frames": 1},
    }
    if strain:
        data["strain_recovery"] = {"model": strain}
    data.update(extra)
    return data
