"""Typed registries: one namespace of model names per kind, with helpful lookup errors."""

from __future__ import annotations

import attrs

from .errors import SceneError
from .interfaces import KIND_SPECS, KINDS


@attrs.frozen
class Entry:
    kind: str
    name: str
    cls: type
    plugin: str


class Registry:
    """Model classes by kind and name. ``add`` is what plugins call from ``impactdem_register``."""

    def __init__(self):
        self._entries: dict[str, dict[str, Entry]] = {k: {} for k in KINDS}
        self.current_plugin = "?"

    def add(self, cls: type) -> type:
        kind, name = getattr(cls, "kind", None), getattr(cls, "name", None)
        if kind not in self._entries:
            raise ValueError(f"{cls.__qualname__}: kind {kind!r} is not one of {KINDS}")
        problems = KIND_SPECS[kind].problems(cls)
        if problems:
            raise ValueError(f"{cls.__qualname__} ({kind} {name!r}) does not satisfy the {kind} "
                             f"contract: " + "; ".join(problems))
        old = self._entries[kind].get(name)
        if old is not None and old.cls is not cls:
            raise ValueError(f"{kind} {name!r} from plugin {self.current_plugin!r} clashes with "
                             f"the one from plugin {old.plugin!r}")
        self._entries[kind][name] = Entry(kind, name, cls, self.current_plugin)
        return cls

    def names(self, kind: str) -> list[str]:
        return sorted(self._entries[kind])

    def entries(self, kind: str | None = None) -> list[Entry]:
        kinds = [kind] if kind else list(KINDS)
        return [e for k in kinds for _, e in sorted(self._entries[k].items())]

    def get(self, kind: str, name, key: str = "") -> Entry:
        """The entry for ``name``; a :class:`SceneError` listing what is installed otherwise."""
        try:
            return self._entries[kind][name]
        except (KeyError, TypeError):
            raise SceneError(key or kind, f"unknown {kind.replace('_', ' ')} model", value=name,
                             allowed=self.names(kind)) from None
