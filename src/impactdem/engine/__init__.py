"""The engine: allocate what the scene's models declare, generate the step, drive it."""

from .simulation import Simulation

__all__ = ["Simulation"]
