"""The built-in models: a plugin like any third-party one, registered through the same hook."""

from ..hookspecs import hookimpl


@hookimpl
def impactdem_register(registry):
    from .boundaries import FixedFace, PrescribedVelocity, RigidWall
    from .lattices.hexagonal import Hexagonal
    from .links.elastic import ElasticLinks
    from .materials import Elastic
    from .shapes import Cylinder, Rectangle
    from .strain.least_squares import LeastSquares

    for cls in (Cylinder, Rectangle, Hexagonal, Elastic, LeastSquares, ElasticLinks, RigidWall,
                FixedFace, PrescribedVelocity):
        registry.add(cls)
