"""Fuzz the example scenes (issue 11): hypothesis mutates them -- delete a key, retype a value,
rescale a number, NaN/inf, unknown keys, wrong nesting, binary garbage -- and ``impactdem check``
(in-process, click's CliRunner) must end with exit 0, 1 or 2, never a traceback, and an exit 2
must name the offending key or path.

Bounded in time: 300 cases, ~15 s (derandomised, so CI is reproducible; raise
IMPACTDEM_FUZZ_EXAMPLES and set IMPACTDEM_FUZZ_RANDOM=1 to search further), and a mutated scene
whose lattice would exceed ``CAP`` elements is only loaded and counted (the estimate module's
count from the extent), not set up.
"""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
import tomllib
from pathlib import Path

from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from impactdem.cli import main
from impactdem.config import load_scene
from impactdem.config.loader import ALL_KEYS
from impactdem.engine.estimate import counts, frame_count
from impactdem.errors import SceneError

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = {p.stem: tomllib.loads(p.read_text()) for p in sorted(ROOT.glob("examples/*.toml"))}
CAP = 4000  # elements: a case is set up in well under a second below this
N_EXAMPLES = int(os.environ.get("IMPACTDEM_FUZZ_EXAMPLES", "300"))
#: What an exit-2 message may name: a scene key (dotted, or a list item), the scene file itself.
_KEYS = "|".join(map(re.escape, [*ALL_KEYS, "scene", "output.path", "--set"]))
KEY_RE = re.compile(rf"(?:{_KEYS})(?:[.\[:]| )")
#: ... or the bad key itself (an unknown one), as the first thing after the file name.
NAMED_RE = re.compile(r'(?:(?:[\w\-]+|"")(?:\.(?:[\w\-]+|""))*(?:\[\d+\])?'
                      r'|"(?:[^"\\]|\\.)*"): ')
OUTCOMES: dict[str, int] = {}


# -- writing any mutated structure as TOML (inline tables, so any nesting is expressible) ------

def _toml(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) \
            else repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def dumps(data: dict) -> str:
    return "".join(f"{json.dumps(k)} = {_toml(v)}\n" for k, v in data.items())


# -- mutations ---------------------------------------------------------------------------

def _paths(node, prefix=()):
    """Every key path into the scene (tables, list items and leaves)."""
    items = node.items() if isinstance(node, dict) else enumerate(node)
    for k, v in items:
        yield (*prefix, k)
        if isinstance(v, dict | list):
            yield from _paths(v, (*prefix, k))


def _get(data, path):
    for p in path:
        data = data[p]
    return data


OTHER_VALUES = st.one_of(st.text(max_size=8), st.integers(-10, 10 ** 6),
                         st.floats(allow_nan=False, allow_infinity=False), st.booleans(),
                         st.lists(st.integers(0, 3), max_size=3), st.builds(dict),
                         st.builds(lambda: {"model": "elastic"}))


@st.composite
def mutation(draw, data):
    paths = list(_paths(data))
    path = draw(st.sampled_from(paths)) if paths else ()
    kind = draw(st.sampled_from(["delete", "retype", "rescale", "nonfinite", "unknown",
                                 "nest", "unnest"]))
    if not path:
        return
    parent, last = _get(data, path[:-1]), path[-1]
    value = parent[last]
    if kind == "delete":
        del parent[last]
    elif kind == "retype":
        parent[last] = draw(OTHER_VALUES)
    elif kind == "rescale":
        if isinstance(value, int | float) and not isinstance(value, bool):
            factor = draw(st.sampled_from([-1.0, 0.0, 1e-9, 1e-3, 0.5, 2.0, 1e3, 1e9]))
            parent[last] = type(value)(value * factor) if isinstance(value, float) \
                else int(value * factor)
    elif kind == "nonfinite":
        parent[last] = draw(st.sampled_from([math.nan, math.inf, -math.inf]))
    elif kind == "unknown":
        table = value if isinstance(value, dict) else parent
        if isinstance(table, dict):
            table[draw(st.sampled_from(["zz_unknown", "Elements_Across", "model2", ""]))] = \
                draw(OTHER_VALUES)
    elif kind == "nest":
        parent[last] = draw(st.sampled_from([{"value": value}, [value], [[value]]]))
    elif kind == "unnest":
        if isinstance(value, dict) and value:
            parent[last] = next(iter(value.values()))
        elif isinstance(value, list) and value:
            parent[last] = value[0]


@st.composite
def scene_bytes(draw):
    """A mutated example scene as file bytes (sometimes with binary garbage spliced in)."""
    name = draw(st.sampled_from(sorted(EXAMPLES)))
    data = json.loads(json.dumps(EXAMPLES[name]))
    for _ in range(draw(st.integers(1, 3))):
        draw(mutation(data))
    text = dumps(data).encode()
    garbage = draw(st.sampled_from(["none"] * 6 + ["splice", "replace", "truncate"]))
    if garbage == "splice":
        at = draw(st.integers(0, len(text)))
        text = text[:at] + draw(st.binary(min_size=1, max_size=32)) + text[at:]
    elif garbage == "replace":
        text = draw(st.binary(max_size=256))
    elif garbage == "truncate":
        text = text[:draw(st.integers(0, len(text)))]
    return name, text


def _small_enough(path) -> bool:
    """Loads and fits under CAP elements (a scene the loader refuses is small: it is refused
    before anything is built)."""
    try:
        scene = load_scene(path)
        frame_count(scene)
        n, _, _ = counts(scene)
    except SceneError:
        return True
    return n <= CAP


@settings(max_examples=N_EXAMPLES, deadline=None,
          derandomize=not os.environ.get("IMPACTDEM_FUZZ_RANDOM"),
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(case=scene_bytes())
def test_mutated_scenes_get_a_clear_answer(case):
    name, text = case
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / f"{name}.toml"
        path.write_bytes(text)
        if not _small_enough(path):
            OUTCOMES["too large (counted only)"] = OUTCOMES.get("too large (counted only)",
                                                               0) + 1
            return
        r = CliRunner().invoke(main, ["check", str(path), "-o", str(Path(d) / "out.nc")])
    assert isinstance(r.exception, SystemExit) or r.exception is None, (
        f"{type(r.exception).__name__}: {r.exception}\n{text[:2000]!r}")
    assert r.exit_code in (0, 1, 2), r.output
    assert "Traceback" not in r.output
    if r.exit_code == 2:
        assert r.stderr.startswith("impactdem: error: "), r.stderr
        msg = r.stderr.removeprefix("impactdem: error: ")
        for source in (f"{path} (--set): ", f"{path}: "):
            msg = msg.removeprefix(source)
        assert KEY_RE.match(msg) or NAMED_RE.match(msg), r.stderr
    key = {0: "accepted (exit 0)", 1: "runtime refusal (exit 1)", 2: "refused (exit 2)"}
    OUTCOMES[key[r.exit_code]] = OUTCOMES.get(key[r.exit_code], 0) + 1


def test_fuzz_outcome_summary():
    """Prints how the cases above ended (run with -s); the fuzz test must have run them."""
    print("fuzz outcomes:", OUTCOMES)
    if OUTCOMES:
        assert sum(OUTCOMES.values()) >= min(N_EXAMPLES, 100)


@st.composite
def override(draw):
    """A ``--set`` text: a real dotted path (or a mangled one) = a TOML-ish or garbage value."""
    name = draw(st.sampled_from(sorted(EXAMPLES)))
    tree = EXAMPLES[name]
    path = draw(st.sampled_from(list(_paths(tree))))
    original = _get(tree, path)
    key = ".".join(map(str, path))
    key = draw(st.sampled_from([key, key, key + ".x", draw(st.text(max_size=12))]))
    plausible = []
    if isinstance(original, int | float) and not isinstance(original, bool):
        plausible = [repr(type(original)(original * f)) for f in (0.5, 0.9, 1.1, 2)]
    value = draw(st.one_of(st.sampled_from(["nan", "inf", "-1", "0", "1e300", "true", "[]",
                                            "[1, 2]", "{a = 1}", "\"\"", "'", "[[1]]",
                                            "elastic", "1e-300"]),
                           st.sampled_from(plausible or ["0"]), st.text(max_size=12)))
    sep = draw(st.sampled_from(["=", "=", "=", "", "==", " = "]))
    return name, f"{key}{sep}{value}"


@settings(max_examples=max(100, 2 * N_EXAMPLES // 3), deadline=None,
          derandomize=not os.environ.get("IMPACTDEM_FUZZ_RANDOM"),
          suppress_health_check=[HealthCheck.too_slow])
@given(cases=st.lists(override(), min_size=1, max_size=3))
def test_mutated_overrides_get_a_clear_answer(cases):
    """The same contract for ``--set`` overrides (one to three, on one example scene)."""
    name = cases[0][0]
    path = ROOT / "examples" / f"{name}.toml"
    args = [a for _, text in cases for a in ("--set", text)]
    try:
        scene = load_scene(path, [t for _, t in cases])
        frame_count(scene)
        if counts(scene)[0] > CAP:
            OUTCOMES["overrides: too large"] = OUTCOMES.get("overrides: too large", 0) + 1
            return
    except SceneError:
        pass
    with tempfile.TemporaryDirectory() as d:
        r = CliRunner().invoke(main, ["check", str(path), *args, "-o", str(Path(d) / "o.nc")])
    assert isinstance(r.exception, SystemExit) or r.exception is None, (
        f"{type(r.exception).__name__}: {r.exception}\n{args}")
    assert r.exit_code in (0, 1, 2) and "Traceback" not in r.output, r.output
    if r.exit_code == 2:
        msg = r.stderr.removeprefix("impactdem: error: ")
        for source in (f"{path} (--set): ", f"{path}: "):
            msg = msg.removeprefix(source)
        assert KEY_RE.match(msg) or NAMED_RE.match(msg), r.stderr
    key = f"overrides: exit {r.exit_code}"
    OUTCOMES[key] = OUTCOMES.get(key, 0) + 1


def test_fuzz_override_summary():
    """Prints how the override cases ended (run with -s)."""
    print("fuzz outcomes:", OUTCOMES)
