"""Exceptions with the exit status the CLI maps them to (2: usage/config, 1: runtime)."""

from __future__ import annotations

import difflib
import json
import re


class ImpactDEMError(Exception):
    """Base class; ``exit_code`` is what the CLI returns."""

    exit_code = 1


class SceneError(ImpactDEMError):
    """A scene file (or ``--set`` override) is invalid. Exit status 2.

    The message names the file, the dotted key path, the bad value and, where known, the allowed
    values with a close-match suggestion.
    """

    exit_code = 2

    def __init__(self, key: str, problem: str, *, value=None, allowed=None, source: str = ""):
        self.key, self.problem, self.value, self.source = key, problem, value, source
        self.allowed = list(allowed) if allowed is not None else None
        super().__init__(self._render())

    def _render(self) -> str:
        where = f"{self.source}: " if self.source else ""
        # an empty key or key segment (a TOML file may have one) still shows, as ""
        key = ".".join(seg or '""' for seg in self.key.split("."))
        if not re.fullmatch(r'(?:[\w\-]+(?:\[\d+\])*|"")(?:\.(?:[\w\-]+(?:\[\d+\])*|""))*',
                            key):  # spaces, brackets, control characters: the key quoted
            key = json.dumps(self.key)
        msg = f"{where}{key}: {self.problem}"
        if self.value is not None:
            msg += f" (got {self.value!r})"
        if self.allowed:
            msg += f"; allowed: {', '.join(map(str, self.allowed))}"
            if isinstance(self.value, str):
                close = difflib.get_close_matches(self.value, [str(a) for a in self.allowed], n=1)
                if close:
                    msg += f". Did you mean {close[0]!r}?"
        return msg

    def with_source(self, source: str) -> SceneError:
        return type(self)(self.key, self.problem, value=self.value, allowed=self.allowed,
                          source=source)


class ModelError(SceneError):
    """A model combination the engine refuses (e.g. an unstable formulation). Exit status 2."""


class HealthError(ImpactDEMError):
    """The run became unphysical (NaN, energy growth, unstable step). Exit status 1."""
