"""Plugin manager: built-ins, then entry points (group ``impactdem``), then local files.

Set ``IMPACTDEM_DISABLE_PLUGIN_AUTOLOAD=1`` to skip the entry points (the built-ins and any local
plugin files named by a scene still load).
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
from pathlib import Path

import pluggy

from . import hookspecs
from .errors import SceneError
from .registry import Registry

AUTOLOAD_ENV = "IMPACTDEM_DISABLE_PLUGIN_AUTOLOAD"
BUILTIN = "impactdem.models"


def _load_file(path: Path):
    name = "impactdem_local_" + hashlib.sha1(str(path).encode()).hexdigest()[:12]
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise SceneError("plugins", "cannot import local plugin file", value=str(path))
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


class Plugins:
    """The pluggy manager, the filled registry and what each plugin registered."""

    def __init__(self, local_files=(), *, autoload: bool | None = None):
        from . import __version__, models

        self.pm = pluggy.PluginManager(hookspecs.PROJECT)
        self.pm.add_hookspecs(hookspecs)
        self.versions: dict[str, str] = {}
        self.pm.register(models, name=BUILTIN)
        self.versions[BUILTIN] = __version__
        if autoload is None:
            autoload = not os.environ.get(AUTOLOAD_ENV)
        if autoload:
            self.pm.load_setuptools_entrypoints(hookspecs.PROJECT)
            for plugin, dist in self.pm.list_plugin_distinfo():
                self.versions[self.pm.get_name(plugin)] = f"{dist.metadata['name']} {dist.version}"
        for f in local_files:
            path = Path(f).resolve()
            if not path.is_file():
                raise SceneError("plugins", "local plugin file not found", value=str(f))
            name = f"local:{path}"
            if self.pm.get_plugin(name) is None:
                self.pm.register(_load_file(path), name=name)
            self.versions[name] = "local file"
        self.registry = Registry()
        self.registered: dict[str, list[str]] = {}
        for impl in self.pm.hook.impactdem_register.get_hookimpls():
            before = {(e.kind, e.name) for e in self.registry.entries()}
            self.registry.current_plugin = impl.plugin_name
            impl.function(registry=self.registry)
            self.registered[impl.plugin_name] = sorted(
                f"{k}:{n}" for k, n in {(e.kind, e.name) for e in self.registry.entries()} - before)
        self.versions = {k: v for k, v in self.versions.items() if k in self.registered}


_cache: dict[tuple, Plugins] = {}


def get_plugins(local_files=()) -> Plugins:
    """Cached :class:`Plugins` for a set of local plugin files."""
    key = (tuple(str(Path(f).resolve()) for f in local_files), os.environ.get(AUTOLOAD_ENV))
    if key not in _cache:
        _cache[key] = Plugins(local_files)
    return _cache[key]
