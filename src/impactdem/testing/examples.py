"""Instances of a model class to run the kit on (used by CI for every installed model).

A class may define ``conformance_examples()`` (a classmethod returning instances); otherwise its
required parameters are filled from :data:`TYPICAL` (OFHC-copper-like values, SI units) and the
rest keep their defaults.
"""

from __future__ import annotations

import attrs

TYPICAL = {"density": 8960.0, "youngs_modulus": 124e9, "poisson_ratio": 0.34,
           "yield_stress": 90e6}


def examples(cls) -> list:
    fn = getattr(cls, "conformance_examples", None)
    if fn is not None:
        return list(fn())
    kwargs = {}
    for f in attrs.fields(cls):
        if f.default is attrs.NOTHING:
            if f.name not in TYPICAL:
                raise ValueError(f"{cls.__qualname__}: no value for the required parameter "
                                 f"{f.name!r}; define conformance_examples()")
            kwargs[f.name] = TYPICAL[f.name]
    return [cls(**kwargs)]
