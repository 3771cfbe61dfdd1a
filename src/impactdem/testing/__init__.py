"""Conformance kit: one check list per model kind, for built-in and third-party models alike.

Use it as pytest parametrisation (one test id per check, like scikit-learn's
``parametrize_with_checks``)::

    from impactdem.testing import parametrize_with_checks

    @parametrize_with_checks([JohnsonCook(density=8960.0, youngs_modulus=124e9,
                                          poisson_ratio=0.34)])
    def test_conformance(model, check):
        check(model)

Check lists: :mod:`impactdem.testing.material` (materials), :mod:`impactdem.testing.link_law`
(link laws), :mod:`impactdem.testing.strain` (strain recoveries). :func:`checks_for` gives the
list for one model; :func:`examples` instances of a registered class to run them on.
"""

from .checks import Check, checks_for, model_id, parametrize_with_checks
from .examples import examples

__all__ = ["Check", "checks_for", "examples", "model_id", "parametrize_with_checks"]
