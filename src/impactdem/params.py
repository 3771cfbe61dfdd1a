"""Helpers to declare model parameters as frozen attrs fields with units and documentation.

Every model in impactdem is a frozen attrs class whose fields are its parameters. ``param`` puts
the SI unit and a one-line description into the field metadata, which ``impactdem models --show``
prints and the scene loader uses for error messages.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import attrs

NOTHING = attrs.NOTHING


def param(default=NOTHING, *, units: str = "1", doc: str = "", validator=None,
          choices: Sequence | None = None, converter=None, kw_only: bool = False):
    """An attrs field with ``units``/``doc``/``choices`` metadata and optional validators."""
    validators = []
    if choices is not None:
        validators.append(one_of(choices))
    if validator is not None:
        validators.extend(validator if isinstance(validator, list | tuple) else [validator])
    return attrs.field(default=default, validator=validators or None, converter=converter,
                       kw_only=kw_only,
                       metadata={"units": units, "doc": doc,
                                 "choices": tuple(choices) if choices else None})


class ParamError(ValueError):
    """Raised by validators; carries the field name so the loader can name the key path."""

    def __init__(self, name: str, value, problem: str, allowed=None):
        self.name, self.value, self.problem, self.allowed = name, value, problem, allowed
        super().__init__(f"{name}: {problem} (got {value!r})")


def _check(cond: bool, attribute, value, problem: str, allowed=None):
    if not cond:
        raise ParamError(attribute.name, value, problem, allowed)


def positive(inst, attribute, value):
    _check(isinstance(value, int | float) and math.isfinite(value) and value > 0,
           attribute, value, "must be a finite number > 0")


def non_negative(inst, attribute, value):
    _check(isinstance(value, int | float) and math.isfinite(value) and value >= 0,
           attribute, value, "must be a finite number >= 0")


def finite(inst, attribute, value):
    _check(isinstance(value, int | float) and math.isfinite(value), attribute, value,
           "must be a finite number")


def in_range(lo, hi, *, lo_open=False, hi_open=False):
    """Validator for lo <= value <= hi (with optional open ends)."""

    def check(inst, attribute, value):
        ok = isinstance(value, int | float) and math.isfinite(value)
        ok = ok and (value > lo if lo_open else value >= lo)
        ok = ok and (value < hi if hi_open else value <= hi)
        b1, b2 = ("(" if lo_open else "["), (")" if hi_open else "]")
        _check(ok, attribute, value, f"must lie in {b1}{lo}, {hi}{b2}")

    return check


def one_of(choices):
    choices = tuple(choices)

    def check(inst, attribute, value):
        _check(value in choices, attribute, value, "is not an allowed value", choices)

    return check


def positive_int(inst, attribute, value):
    _check(isinstance(value, int) and not isinstance(value, bool) and value > 0,
           attribute, value, "must be an integer > 0")


def describe(cls) -> list[dict]:
    """Parameter table of a model class: name, type, default, units, doc, choices."""
    rows = []
    for f in attrs.fields(cls):
        if f.name.startswith("_"):
            continue
        default = f.default
        if isinstance(default, attrs.Factory):
            default = default.factory()
        rows.append({"name": f.name, "type": getattr(f.type, "__name__", str(f.type)),
                     "default": "(required)" if default is NOTHING else default,
                     "units": f.metadata.get("units", ""), "doc": f.metadata.get("doc", ""),
                     "choices": f.metadata.get("choices")})
    return rows
