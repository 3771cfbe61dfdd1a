"""Hook specifications of impactdem (pluggy project name ``impactdem``).

A plugin is any module or object with functions decorated by :data:`hookimpl`. The built-in
models are a plugin like any other (``impactdem.models``); third-party packages expose theirs
through the entry-point group ``impactdem``; a scene can name local plugin files.
"""

from __future__ import annotations

import pluggy

PROJECT = "impactdem"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


@hookspec
def impactdem_register(registry):
    """Add models to ``registry`` with ``registry.add(ModelClass)``.

    Called once per plugin when the plugin manager is built. ``ModelClass`` is a frozen attrs
    class with class attributes ``kind`` (one of :data:`impactdem.interfaces.KINDS`) and
    ``name`` (the string a scene uses in ``model = "..."``).
    """
