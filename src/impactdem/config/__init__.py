"""Scene files: TOML -> validated, frozen attrs objects (see docs/scenes.md)."""

from .loader import load_scene, parse_override, scene_from_dict
from .scene import Health, Initial, Output, Scene, Time

__all__ = ["Health", "Initial", "Output", "Scene", "Time", "load_scene", "parse_override",
           "scene_from_dict"]
