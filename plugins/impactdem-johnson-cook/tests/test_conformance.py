"""The package's own test: its materials pass impactdem's material kit, one test id per check
(run with ``pytest plugins/impactdem-johnson-cook``; the core's CI runs the same kit on every
installed model in tests/test_kit_models.py)."""

from impactdem_johnson_cook import MODELS

from impactdem.testing import examples, parametrize_with_checks


@parametrize_with_checks([m for cls in MODELS for m in examples(cls)])
def test_conformance(model, check):
    check(model)
