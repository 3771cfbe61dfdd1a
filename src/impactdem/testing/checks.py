"""Check records and pytest parametrisation (one test id per check, like scikit-learn's
``parametrize_with_checks``).

A plugin author writes::

    from impactdem.testing import parametrize_with_checks

    @parametrize_with_checks([MyMaterial(density=..., ...)])
    def test_conformance(model, check):
        check(model)

and gets one test per (model, check), e.g. ``test_conformance[johnson-cook-objectivity]``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

import attrs


@attrs.frozen
class Check:
    """One conformance check: ``check(model)`` raises AssertionError when the model fails."""

    name: str
    function: Callable = attrs.field(repr=False)
    kwargs: dict = attrs.field(factory=dict, repr=False)

    def __call__(self, model) -> None:
        self.function(model, **self.kwargs)


def checks_for(model, **options) -> list[Check]:
    """The checks that apply to ``model`` (by its ``kind``); ``options`` go to the kind's list
    (e.g. ``max_examples``)."""
    kind = getattr(model, "kind", None)
    if kind == "material":
        from .material import material_checks

        return list(material_checks(model, **options))
    if kind == "link_law":
        from .link_law import link_law_checks

        return list(link_law_checks(model, **options))
    if kind == "lattice":
        from .lattice import lattice_checks

        return list(lattice_checks(model, **options))
    if kind == "strain_recovery":
        from .strain import strain_recovery_checks

        return list(strain_recovery_checks(model, **options))
    if kind == "shape":
        from .shape import shape_checks

        return list(shape_checks(model, **options))
    if kind == "failure":
        from .failure import failure_checks

        return list(failure_checks(model, **options))
    if kind == "contact":
        from .contact import contact_checks

        return list(contact_checks(model, **options))
    raise ValueError(f"no conformance checks for kind {kind!r} yet (materials, link laws, "
                     f"lattices, shapes, strain recoveries, failure criteria and contact "
                     f"laws have them)")


def model_id(model) -> str:
    """``name`` plus the parameters that differ from their defaults, e.g.
    ``mls(basis=quadratic)``."""
    parts = []
    for f in attrs.fields(type(model)) if attrs.has(type(model)) else ():
        if f.default is attrs.NOTHING or f.name.startswith("_"):
            continue
        value = getattr(model, f.name)
        default = f.default.factory() if isinstance(f.default, attrs.Factory) else f.default
        if value != default:
            parts.append(f"{f.name}={value}")
    name = getattr(model, "name", type(model).__name__)
    return f"{name}({','.join(parts)})" if parts else name


def parametrize_with_checks(models: Iterable, *, expected_failures: dict | None = None,
                            **options):
    """``pytest.mark.parametrize("model, check", ...)`` over every check of every model.

    ``expected_failures``: {test id: reason} marked ``xfail(strict=True)``, so a known failure is
    asserted rather than hidden (and the mark must go once the model is fixed).
    """
    import pytest

    expected_failures = expected_failures or {}
    params = []
    for model in models:
        for check in checks_for(model, **options):
            ident = f"{model_id(model)}-{check.name}"
            marks = ([pytest.mark.xfail(strict=True, reason=expected_failures[ident])]
                     if ident in expected_failures else [])
            params.append(pytest.param(model, check, id=ident, marks=marks))
    return pytest.mark.parametrize("model, check", params)
