"""Plugins fail alone (issue 9, "plugin loading like xarray's backends"): a package that fails
to import or to register gives a PluginWarning naming the package and the error, is listed in
Plugins.failed and contributes nothing, while the others load; two plugins registering the same
name are reported in Plugins.duplicates (the first keeps it)."""

from __future__ import annotations

import importlib.metadata
import textwrap

import pytest

from impactdem import plugins as plugins_mod
from impactdem.plugins import Plugins, PluginWarning

GOOD = """
import attrs
from impactdem.hookspecs import hookimpl
from impactdem.interfaces import Model

@attrs.frozen
class Law(Model):
    kind = "link_law"
    name = "{name}"

@hookimpl
def impactdem_register(registry):
    registry.add(Law)
"""


@pytest.fixture
def fake_entry_points(tmp_path, monkeypatch):
    """Install modules as extra entry points of group impactdem (next to the real ones)."""
    monkeypatch.syspath_prepend(str(tmp_path))
    real = plugins_mod.entry_points()
    extra = []

    def add(ep_name: str, source: str):
        module = f"fake_{ep_name.replace('-', '_')}_{tmp_path.name[-8:].replace('-', '_')}"
        (tmp_path / f"{module}.py").write_text(textwrap.dedent(source))
        extra.append(importlib.metadata.EntryPoint(ep_name, module, "impactdem"))
        return module

    monkeypatch.setattr(plugins_mod, "entry_points", lambda: real + extra)
    return add


def test_a_plugin_that_fails_to_import_is_reported_and_the_others_load(fake_entry_points):
    bad = fake_entry_points("broken", "import numpy\nraise ImportError('needs libfoo 2.0')\n")
    fake_entry_points("fine", GOOD.format(name="fine-law"))
    with pytest.warns(PluginWarning, match=rf"'broken' from package {bad} failed to import: "
                                           r"ImportError: needs libfoo 2.0"):
        p = Plugins(autoload=True)
    assert [(f.plugin, f.stage) for f in p.failed] == [("broken", "import")]
    assert "ImportError: needs libfoo 2.0" in p.failed[0].error
    assert "fine-law" in p.registry.names("link_law")
    # the real installed packages still load
    assert "johnson-cook" in p.registry.names("material")
    assert "central" in p.registry.names("link_law")
    assert "broken" not in p.registered and "broken" not in p.versions


def test_a_plugin_whose_register_hook_raises_contributes_nothing(fake_entry_points):
    fake_entry_points("half", GOOD.format(name="half-law").replace(
        "    registry.add(Law)", "    registry.add(Law)\n    raise RuntimeError('oops')"))
    with pytest.warns(PluginWarning, match=r"'half' .* failed to register: RuntimeError: oops"):
        p = Plugins(autoload=True)
    assert [(f.plugin, f.stage) for f in p.failed] == [("half", "register")]
    assert "half-law" not in p.registry.names("link_law")  # the add before the error is undone


def test_two_plugins_with_the_same_name_are_reported(fake_entry_points):
    fake_entry_points("first", GOOD.format(name="twin-law"))
    fake_entry_points("second", GOOD.format(name="twin-law"))
    fake_entry_points("shadow", GOOD.format(name="mls-stress"))
    with pytest.warns(PluginWarning, match="registered by both"):
        p = Plugins(autoload=True)
    dups = {(d.name, d.kept, d.dropped) for d in p.duplicates}
    assert dups == {("twin-law", "first", "second"), ("mls-stress", "impactdem.models", "shadow")}
    assert p.registry.get("link_law", "twin-law").plugin == "first"
    assert p.registry.get("link_law", "mls-stress").plugin == "impactdem.models"
    assert p.failed == []


def test_installed_plugins_load_without_warnings(recwarn):
    p = Plugins(autoload=True)
    assert not [w for w in recwarn if issubclass(w.category, PluginWarning)]
    assert p.failed == [] and p.duplicates == []
    assert p.registered["johnson-cook"] == ["material:cowper-symonds", "material:johnson-cook"]
    assert p.versions["johnson-cook"] == "impactdem-johnson-cook 0.1.0"
