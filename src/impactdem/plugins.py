"""Plugin manager: built-ins, then entry points (group ``impactdem``), then local files.

Entry-point plugins fail alone (as xarray's backends): a package that fails to import, or whose
``impactdem_register`` raises, gives a :class:`PluginWarning` naming the package and the error,
is listed in :attr:`Plugins.failed`, and contributes nothing; the others still load. Two plugins
registering the same (kind, name) are reported in :attr:`Plugins.duplicates` (with a warning):
the first one registered keeps the name (the built-ins register first), the later entry-point
plugin's model is dropped. The built-ins and the local plugin files a scene names are not
tolerated this way: their errors (a clash included) are raised, since the scene asked for them
explicitly.

Set ``IMPACTDEM_DISABLE_PLUGIN_AUTOLOAD=1`` to skip the entry points (the built-ins and any local
plugin files named by a scene still load).
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.metadata
import os
import sys
import warnings
from pathlib import Path

import attrs
import pluggy

from . import hookspecs
from .errors import SceneError
from .interfaces import KINDS
from .registry import Registry

AUTOLOAD_ENV = "IMPACTDEM_DISABLE_PLUGIN_AUTOLOAD"
BUILTIN = "impactdem.models"


class PluginWarning(UserWarning):
    """An installed plugin could not be loaded or registered a clashing name."""


@attrs.frozen
class Failure:
    """A plugin that did not load: entry-point name, package ("name version"), what failed
    (``"import"`` or ``"register"``) and the error (``"ExceptionType: message"``)."""

    plugin: str
    package: str
    stage: str
    error: str

    def __str__(self) -> str:
        return (f"plugin {self.plugin!r} from package {self.package} failed to "
                f"{self.stage}: {self.error}")


@attrs.frozen
class Duplicate:
    """A (kind, name) registered by two plugins: ``kept`` owns it, ``dropped`` was ignored."""

    kind: str
    name: str
    kept: str
    dropped: str

    def __str__(self) -> str:
        return (f"{self.kind} {self.name!r} is registered by both {self.kept!r} and "
                f"{self.dropped!r}; using the one from {self.kept!r}")


def _load_file(path: Path):
    name = "impactdem_local_" + hashlib.sha1(str(path).encode()).hexdigest()[:12]
    if name in sys.modules:
        return sys.modules[name]
    if path.suffix not in importlib.machinery.all_suffixes():  # no loader for the file
        raise SceneError("plugins", "cannot import local plugin file", value=str(path))
    from .engine.compile_child import exec_file  # (the engine imports this module)

    return exec_file(name, path)


def entry_points() -> list:
    """The installed entry points of group ``impactdem`` (a function so tests can replace it)."""
    return list(importlib.metadata.entry_points(group=hookspecs.PROJECT))


def _package(ep) -> str:
    dist = getattr(ep, "dist", None)
    if dist is not None:
        return f"{dist.metadata['name']} {dist.version}"
    return ep.value.split(":")[0]


def _error(e: BaseException) -> str:
    return f"{type(e).__name__}: {e}"


class _Staging:
    """What a plugin's ``impactdem_register`` sees: records ``add`` calls (applied only when the
    hook returns without error), delegates everything else to the real registry."""

    def __init__(self, registry: Registry):
        self._registry = registry
        self.added: list[type] = []

    def add(self, cls: type) -> type:
        self.added.append(cls)
        return cls

    def __getattr__(self, name):
        return getattr(self._registry, name)


class Plugins:
    """The pluggy manager, the filled registry, what each plugin registered, and what failed."""

    def __init__(self, local_files=(), *, autoload: bool | None = None):
        from . import __version__, models

        self.pm = pluggy.PluginManager(hookspecs.PROJECT)
        self.pm.add_hookspecs(hookspecs)
        self.versions: dict[str, str] = {}
        self.failed: list[Failure] = []
        self.duplicates: list[Duplicate] = []
        self._tolerant: set[str] = set()
        self.pm.register(models, name=BUILTIN)
        self.versions[BUILTIN] = __version__
        if autoload is None:
            autoload = not os.environ.get(AUTOLOAD_ENV)
        if autoload:
            self._load_entry_points()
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
            self._register(impl)
        self.versions = {k: v for k, v in self.versions.items() if k in self.registered}

    def _fail(self, plugin: str, package: str, stage: str, e: BaseException) -> None:
        failure = Failure(plugin, package, stage, _error(e))
        self.failed.append(failure)
        warnings.warn(f"impactdem: {failure}; its models are not available", PluginWarning,
                      stacklevel=3)

    def _load_entry_points(self) -> None:
        for ep in entry_points():
            if self.pm.get_plugin(ep.name) is not None or self.pm.is_blocked(ep.name):
                continue
            package = _package(ep)
            try:
                plugin = ep.load()
                self.pm.register(plugin, name=ep.name)
            except Exception as e:  # noqa: BLE001 - any error of a third-party import
                self._fail(ep.name, package, "import", e)
                continue
            self.versions[ep.name] = package
            self._tolerant.add(ep.name)

    def _register(self, impl) -> None:
        name = impl.plugin_name
        staging = _Staging(self.registry)
        self.registry.current_plugin = name
        try:
            impl.function(registry=staging)
        except Exception as e:  # noqa: BLE001
            if name not in self._tolerant:
                raise
            self._fail(name, self.versions.get(name, "?"), "register", e)
            return
        mine = []
        for cls in staging.added:
            kind, model = getattr(cls, "kind", None), getattr(cls, "name", None)
            if name in self._tolerant and kind in KINDS and model in self.registry.names(kind):
                old = self.registry.get(kind, model)
                if old.cls is not cls:
                    dup = Duplicate(kind, model, old.plugin, name)
                    self.duplicates.append(dup)
                    warnings.warn(f"impactdem: {dup}", PluginWarning, stacklevel=3)
                continue
            try:
                self.registry.add(cls)
            except ValueError as e:
                if name not in self._tolerant:
                    raise
                self._fail(name, self.versions.get(name, "?"), "register", e)
                continue
            mine.append(f"{kind}:{model}")
        self.registered[name] = sorted(mine)


_cache: dict[tuple, Plugins] = {}


def get_plugins(local_files=()) -> Plugins:
    """Cached :class:`Plugins` for a set of local plugin files."""
    key = (tuple(str(Path(f).resolve()) for f in local_files), os.environ.get(AUTOLOAD_ENV))
    if key not in _cache:
        _cache[key] = Plugins(local_files)
    return _cache[key]
