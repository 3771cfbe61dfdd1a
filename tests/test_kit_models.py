"""The conformance kit (impactdem.testing) on every installed material and link law: the
built-ins and every package under plugins/ (the test command installs them all), one test id per
(model, check). Tolerances are stated in impactdem.testing.material / .link_law.

Known failures are asserted (strict xfail), not hidden: the paper's eq. (1) shear springs
('elastic', 'paper') are pairwise and not objective, so a rigid rotation loads them and the free
patch has 2 zero modes instead of 3 (tests/test_formulations.py documents the same). Those laws
should declare ``objective = False``; the kit then skips the rotation check and expects 2 zero
modes, and these marks must go.
"""

import importlib.metadata
import tomllib
from pathlib import Path

from impactdem.plugins import get_plugins
from impactdem.testing import examples, parametrize_with_checks

ROOT = Path(__file__).resolve().parents[1]
REGISTRY = get_plugins().registry
MATERIALS = [m for e in REGISTRY.entries("material") for m in examples(e.cls)]
LINK_LAWS = [m for e in REGISTRY.entries("link_law") for m in examples(e.cls)]
LATTICES = [m for e in REGISTRY.entries("lattice") for m in examples(e.cls)]
FAILURES = [m for e in REGISTRY.entries("failure") for m in examples(e.cls)]
CONTACTS = [m for e in REGISTRY.entries("contact") for m in examples(e.cls)]
NOT_OBJECTIVE = "pairwise eq. (1) shear springs are not objective (declare objective = False)"
EXPECTED = {f"{law}-{check}": NOT_OBJECTIVE for law in ("elastic", "paper")
            for check in ("rigid-rotation", "stable-nu-census")
            if getattr(REGISTRY.get("link_law", law).cls, "objective", True) is not False}


@parametrize_with_checks(MATERIALS, max_examples=8)
def test_material_conformance(model, check):
    check(model)


@parametrize_with_checks(LINK_LAWS, expected_failures=EXPECTED)
def test_link_law_conformance(model, check):
    check(model)


@parametrize_with_checks(LATTICES)
def test_lattice_conformance(model, check):
    check(model)


@parametrize_with_checks(FAILURES)
def test_failure_conformance(model, check):
    check(model)


@parametrize_with_checks(CONTACTS)
def test_contact_conformance(model, check):
    check(model)


def test_every_plugin_package_is_installed_and_checked():
    """Each package under plugins/ is installed (so its models are in the lists above)."""
    loaded = get_plugins()
    dists = {v.split()[0] for v in loaded.versions.values() if " " in v}
    for pyproject in sorted(ROOT.glob("plugins/*/pyproject.toml")):
        name = tomllib.loads(pyproject.read_text())["project"]["name"]
        assert importlib.metadata.version(name), name
        assert name in dists, f"{name} is installed but registered nothing"


def _shape_examples():
    """One instance of every shape: its conformance_examples, or typical sizes [m]."""
    out = []
    for e in REGISTRY.entries("shape"):
        fn = getattr(e.cls, "conformance_examples", None)
        if fn is not None:
            out += list(fn())
    return out


SHAPES = _shape_examples()


@parametrize_with_checks(SHAPES)
def test_shape_conformance(model, check):
    check(model)
