"""The built-in models: a plugin like any third-party one, registered through the same hook.

Each module listed in ``BUILTIN_MODULES`` exposes ``MODELS``, a tuple of model classes.
"""

import importlib

from ..hookspecs import hookimpl

BUILTIN_MODULES = (
    "shapes", "assembly", "lattices.hexagonal", "materials", "strain.least_squares", "strain.mls",
    "links.elastic", "links.paper", "links.mls_shear", "links.mls_stress",
    "failure.max_stress", "failure.cohesive", "contact.coulomb", "body_forces", "boundaries",
    "relaxation",
    "shapes3d", "lattices.fcc", "strain.least_squares3d", "links.paper3d", "links.mls_stress3d",
    "boundaries3d",
)


@hookimpl
def impactdem_register(registry):
    for name in BUILTIN_MODULES:
        module = importlib.import_module(f"{__name__}.{name}")
        for cls in module.MODELS:
            registry.add(cls)
