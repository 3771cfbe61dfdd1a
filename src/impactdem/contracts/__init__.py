"""Typed contracts, one per model kind: what a model class must provide to be registered.

Each contract module defines a base class (which a model may inherit, as the built-ins do) and
``problems(cls) -> list[str]``, which the registry calls when a class registers: a class that
lacks a member of its kind's contract is refused with the list of what is missing, whether or not
it inherits the base class (duck typing is allowed; missing members are not).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

import attrs


def missing_members(cls, required: Iterable[tuple[str, str]]) -> list[str]:
    """Problems for the (member, description) pairs that ``cls`` does not have (or that are
    empty strings)."""
    out = []
    for name, what in required:
        value = getattr(cls, name, None)
        if value is None or (isinstance(value, str) and not value):
            out.append(f"missing {name!r} ({what})")
    return out


def attrs_model_problems(cls) -> list[str]:
    """What every model of every kind needs: a frozen attrs class with ``kind`` and ``name``."""
    out = []
    if not attrs.has(cls):
        out.append("a model must be an attrs class (@attrs.frozen)")
    if not isinstance(getattr(cls, "name", None), str) or not cls.name:
        out.append("a model needs a non-empty string class attribute `name`")
    for meth in ("validate", "setup"):
        if not callable(getattr(cls, meth, None)):
            out.append(f"missing method {meth!r} (impactdem.interfaces.Model provides a default)")
    return out


def simple_contract(*required: tuple[str, str]) -> Callable[[type], list[str]]:
    """A ``problems`` function for a contract that only lists required members."""

    def problems(cls) -> list[str]:
        return missing_members(cls, required)

    return problems


from .material import Material, YieldLaw  # noqa: E402  (the material contract's public names)

__all__ = ["Material", "YieldLaw", "attrs_model_problems", "missing_members", "simple_contract"]
