"""impactdem plugin: viscoplastic materials ``johnson-cook`` and ``cowper-symonds``.

Installed separately (``pip install -e plugins/impactdem-johnson-cook``); found through the
entry-point group ``impactdem``. The core never imports this package.
"""

from __future__ import annotations

from impactdem.hookspecs import hookimpl

from .materials import MODELS, CowperSymonds, JohnsonCook

__version__ = "0.1.0"
__all__ = ["CowperSymonds", "JohnsonCook", "MODELS"]


@hookimpl
def impactdem_register(registry):
    for cls in MODELS:
        registry.add(cls)
