"""Regenerate docs/scenes.md from the registry: ``python docs/make_scene_reference.py``.

Every model parameter table comes from the models' own attrs fields (units, defaults, docs), so
the reference cannot drift from the code. Third-party plugins that are installed appear too.
"""

import inspect
from pathlib import Path

from impactdem.config.scene import Health, Initial, Output, Time
from impactdem.interfaces import KIND_TITLES
from impactdem.params import describe
from impactdem.plugins import Plugins

HEADER = """# Scene files

A scene is a TOML file; `impactdem check SCENE` validates it and prints the derived quantities,
`impactdem run SCENE` runs it. SI units everywhere (m, s, kg, Pa, m/s). Any key can be overridden
from the command line: `--set lattice.elements_across=16`, `--set boundary.0.position=1e-3`,
`--set link_law.model='"mls-shear"'` (values are read as TOML; a bare word is a string).

The whole scene is validated before anything is compiled. An unknown key, a wrong type, a value
out of range, a missing required key or an unknown model name stops with exit status 2 and a
message naming the file, the key path, the bad value and the allowed values (with a close-match
suggestion).

## Layout

| key | what |
|---|---|
| `name` | run name (default: file stem); the output is `<name>.nc` unless `output.path` or `-o` |
| `description` | free text |
| `plugins` | list of local plugin files (paths relative to the scene file) to load |
| `allow_unstable` | run a model combination that its own checks refuse (default `false`) |
| `threads` | threads of the compiled step for `impactdem run` (`--threads` wins; default: `$IMPACTDEM_THREADS`, else all cores for lattices of 200,000 elements or more, one below); speed only, results agree to round-off |
| `[body]` | `shape = "cylinder"` (axisymmetric rings) or `"rectangle"` (plane strain) + its keys |
| `[lattice]` | `model = "hexagonal"` (default) + resolution |
| `[material]` | `model = ...` + material constants (required) |
| `[link_law]` | the force formulation (`mls-stress`, Mode H, when omitted; see below) |
| `[strain_recovery]` | `"least-squares"` or `"mls"`; added when the link law needs one |
| `[failure]`, `[contact]` | reserved for failure criteria and contact laws (plugins) |
| `[[boundary]]` | any number of boundary conditions, each with `model = ...` |
| `[initial]`, `[time]`, `[output]`, `[health]` | see below |

The link law defaults to `mls-stress` (Mode H, stable for any nu) when `[link_law]` is omitted;
the validated scenes name it explicitly. Faces for boundary conditions: `bottom`, `top` (the ends
along axis 1), `axis`/`left` (first column), `outer`/`right` (last column). Axes: `r`, `z` in
axisymmetry, `x`, `y` in plane strain.

## Sections and models

"""


def table(cls) -> str:
    rows = describe(cls)
    if not rows:
        return "(no parameters)"
    out = ["| key | units | default | meaning |", "|---|---|---|---|"]
    for r in rows:
        choices = f" One of: {', '.join(r['choices'])}." if r["choices"] else ""
        default = "required" if r["default"] == "(required)" else f"`{r['default']!r}`"
        out.append(f"| `{r['name']}` | {r['units']} | {default} | {r['doc']}{choices} |")
    return "\n".join(out)


def main():
    parts = [HEADER]
    for section, cls in (("initial", Initial), ("time", Time), ("output", Output),
                         ("health", Health)):
        parts.append(f"### `[{section}]`\n\n{inspect.getdoc(cls)}\n\n{table(cls)}\n")
    registry = Plugins(autoload=False).registry
    for kind, title in KIND_TITLES.items():
        for e in registry.entries(kind):
            doc = (inspect.getdoc(e.cls) or "").split("\n\n")[0].replace("\n", " ")
            parts.append(f"### {title} `{e.name}`\n\n{doc}\n\n{table(e.cls)}\n")
    path = Path(__file__).with_name("scenes.md")
    path.write_text("\n".join(parts))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
