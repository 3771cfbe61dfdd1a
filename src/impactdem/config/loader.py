"""Load and validate a scene: every key, type, range and model name is checked before anything
is compiled; errors name the file, the dotted key, the bad value and the allowed values."""

from __future__ import annotations

import difflib
import math
import tomllib
import types
import typing
from pathlib import Path

import attrs

from ..errors import SceneError
from ..interfaces import KIND_TABLE
from ..params import ParamError
from .scene import Health, Initial, Output, Scene, Time

#: Model sections: scene key -> (registry kind, selector key, default model name or None); derived
#: from the kinds table (interfaces.KIND_TABLE). Kinds that take a list are MANY_SECTIONS.
MODEL_SECTIONS = {s.section: (s.kind, s.selector, s.default) for s in KIND_TABLE if not s.many}
MANY_SECTIONS = {s.section: s.kind for s in KIND_TABLE if s.many}
PLAIN_SECTIONS = {"initial": Initial, "time": Time, "output": Output, "health": Health}
TOP_KEYS = {"name": str, "description": str, "plugins": tuple[str, ...], "allow_unstable": bool,
            "threads": int}
ALL_KEYS = sorted([*MODEL_SECTIONS, *MANY_SECTIONS, *PLAIN_SECTIONS, *TOP_KEYS])


#: Magnitudes a float input may have (SI units). Impact mechanics spans about 1e-12 .. 1e15
#: (nanosecond steps, GPa moduli, penalty stiffnesses); beyond these bounds products of a few
#: inputs over- or underflow float64 during set-up.
MIN_MAGNITUDE, MAX_MAGNITUDE = 1e-30, 1e30


def _typename(tp) -> str:
    return getattr(tp, "__name__", str(tp))


def coerce(value, tp, key: str):
    """Check ``value`` against the annotation ``tp`` (TOML ints are accepted as floats)."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        for alt in typing.get_args(tp):
            if alt is type(None):
                if value is None:
                    return None
                continue
            try:
                return coerce(value, alt, key)
            except SceneError as e:
                if "finite" in e.problem:  # the right type, but nan or inf: say that
                    raise
                continue
        raise SceneError(key, "has the wrong type, expected "
                         + " or ".join(_typename(a) for a in typing.get_args(tp)
                                       if a is not type(None)), value=value)
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, list | tuple):
            raise SceneError(key, "must be a list", value=value)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(coerce(v, args[0], f"{key}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise SceneError(key, f"must be a list of {len(args)} values", value=value)
        return tuple(coerce(v, a, f"{key}[{i}]") for i, (v, a) in enumerate(zip(value, args,
                                                                                 strict=True)))
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise SceneError(key, "must be a number", value=value)
        if not math.isfinite(value):
            raise SceneError(key, "must be a finite number (nan and inf are not accepted)",
                             value=value)
        if value != 0 and not MIN_MAGNITUDE <= abs(value) <= MAX_MAGNITUDE:
            raise SceneError(key, f"is outside the supported magnitude {MIN_MAGNITUDE:g} .. "
                             f"{MAX_MAGNITUDE:g} (SI units; 0 is allowed)", value=value)
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise SceneError(key, "must be an integer", value=value)
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise SceneError(key, "must be true or false", value=value)
        return value
    if tp is str:
        if not isinstance(value, str):
            raise SceneError(key, "must be a string", value=value)
        return value
    return value


def structure(cls, data, key: str, *, skip=()):
    """Build the frozen attrs ``cls`` from a TOML table, validating every key."""
    if not isinstance(data, dict):
        raise SceneError(key, "must be a table", value=data)
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in attrs.fields(cls) if f.init and not f.name.startswith("_")}
    for k in data:
        if k in skip:
            continue
        if k not in fields:
            close = difflib.get_close_matches(k, list(fields), n=1)
            hint = f". Did you mean {close[0]!r}?" if close else ""
            owner = getattr(cls, "name", cls.__name__)
            allowed = (f"; allowed: {', '.join(sorted(fields))}" if fields
                       else f"; {owner!r} takes no parameters")
            raise SceneError(f"{key}.{k}" if key else k, "unknown key"
                             + (f" for {owner}" if key else "") + f"{allowed}{hint}")
    kwargs = {}
    for name, f in fields.items():
        sub = f"{key}.{name}" if key else name
        if name in data:
            kwargs[name] = coerce(data[name], hints.get(name, typing.Any), sub)
        elif f.default is attrs.NOTHING:
            raise SceneError(sub, "required key is missing"
                             + (f" ({f.metadata.get('doc')}, [{f.metadata.get('units')}])"
                                if f.metadata.get("doc") else ""))
    try:
        return cls(**kwargs)
    except ParamError as e:
        raise SceneError(f"{key}.{e.name}" if key else e.name, e.problem, value=e.value,
                         allowed=e.allowed) from None


def _model(registry, section: str, data, default, key: str | None = None):
    """The model of a section table; ``key``: the dotted key errors name (default the
    section)."""
    kind, selector, _ = MODEL_SECTIONS[section]
    key = key or section
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise SceneError(key, "must be a table", value=data)
    name = data.get(selector, default)
    if name is None:
        raise SceneError(f"{key}.{selector}", "required key is missing",
                         allowed=registry.names(kind))
    entry = registry.get(kind, name, f"{key}.{selector}")
    return structure(entry.cls, data, key, skip=(selector,))


def resolve_body_models(registry, data: dict, shape):
    """The own models of every part of a ``bodies`` shape: each part's table laid over the
    scene's section of the same name (its keys win), or alone when it names another model;
    ``model = "none"`` switches an optional kind (failure, strain_recovery) off for the body."""
    per_part = []
    for k in range(len(shape.parts)):
        models = {}
        for section, table in shape.own_sections(k).items():
            _, selector, default = MODEL_SECTIONS[section]
            if default == "" and table.get(selector) == "none":  # an optional kind switched off
                if len(table) > 1:
                    raise SceneError(f"body.parts.{k}.{section}", f"{selector} = \"none\" "
                                     "takes no other keys", value=sorted(table))
                models[MODEL_SECTIONS[section][0]] = None
                continue
            base = data.get(section) or {}
            switched = selector in table and table[selector] != base.get(selector, default)
            merged = dict(table) if switched or not isinstance(base, dict) else {**base, **table}
            models[MODEL_SECTIONS[section][0]] = _model(
                registry, section, merged, default, key=f"body.parts.{k}.{section}")
        per_part.append(models)
    return shape.with_body_models(per_part)


def set_dotted(data: dict, dotted: str, value) -> None:
    """Set ``a.b.0.c = value`` in nested dicts/lists (list indices as integers)."""
    parts = dotted.split(".")
    node = data
    for i, part in enumerate(parts[:-1]):
        nxt_is_index = parts[i + 1].isdigit()
        if isinstance(node, list):
            idx = int(part)
            if idx >= len(node):
                raise SceneError(dotted, f"index {idx} is out of range (the list has {len(node)})")
            node = node[idx]
            continue
        if part not in node:
            node[part] = [] if nxt_is_index else {}
        node = node[part]
    last = parts[-1]
    if isinstance(node, list):
        if not last.isdigit() or int(last) >= len(node):
            raise SceneError(dotted, "is not a valid list index")
        node[int(last)] = value
    else:
        node[last] = value


def parse_override(text: str) -> tuple[str, object]:
    """``key.path=value``; the value is read as TOML, or as a bare string if that fails."""
    if "=" not in text:
        raise SceneError(text, "an override must look like dotted.key=value")
    key, raw = text.split("=", 1)
    key, raw = key.strip(), raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def scene_from_dict(data: dict, registry, *, source: str = "",
                    base_dir: Path | None = None) -> Scene:
    """Validate a scene dictionary into a :class:`Scene` (raises :class:`SceneError`)."""
    try:
        return _scene_from_dict(data, registry, source, base_dir)
    except SceneError as e:
        raise e.with_source(source) from None


def _scene_from_dict(data, registry, source, base_dir):
    for k in data:
        if k not in ALL_KEYS:
            raise SceneError(k, "unknown top-level key", value=k, allowed=ALL_KEYS)
    top = {k: coerce(data[k], tp, k) for k, tp in TOP_KEYS.items() if k in data}
    for spec in KIND_TABLE:
        if spec.default is None and spec.section not in data:
            raise SceneError(spec.section, f"required section is missing (it names the "
                             f"{spec.title}: {spec.selector} = \"...\")",
                             allowed=registry.names(spec.kind))
    if "time" not in data:
        raise SceneError("time", "required section is missing (at least time.end [s])")
    models = {}
    for section, (_, _, default) in MODEL_SECTIONS.items():
        if default == "" and section not in data:
            models[section] = None
            continue
        models[section] = _model(registry, section, data.get(section), default)
    if getattr(models["body"], "heterogeneous", False):
        models["body"] = resolve_body_models(registry, data, models["body"])
    many = {kind: _model_list(registry, section, kind, data.get(section, []))
            for section, kind in MANY_SECTIONS.items()}
    plain = {k: structure(cls, data[k], k) for k, cls in PLAIN_SECTIONS.items() if k in data}
    plugins = tuple(str((base_dir / p) if base_dir and not Path(p).is_absolute() else p)
                    for p in top.pop("plugins", ()))
    name = top.pop("name", Path(source).stem if source else "scene")
    fields = {MODEL_SECTIONS[sec][0]: m for sec, m in models.items()}
    return Scene(name=name, plugins=plugins, source=source, raw=data, **fields, **many, **plain,
                 **top)


def _model_list(registry, section: str, kind: str, tables) -> tuple:
    """The models of an array-of-tables section such as ``[[boundary]]``."""
    if isinstance(tables, dict):
        tables = [tables]
    if not isinstance(tables, list):
        raise SceneError(section, f"must be an array of tables ([[{section}]])", value=tables)
    out = []
    for i, b in enumerate(tables):
        if not isinstance(b, dict) or "model" not in b:
            raise SceneError(f"{section}.{i}.model", "required key is missing",
                             allowed=registry.names(kind))
        entry = registry.get(kind, b["model"], f"{section}.{i}.model")
        out.append(structure(entry.cls, b, f"{section}.{i}", skip=("model",)))
    return tuple(out)


def load_scene(path, overrides=(), plugins=None, notes: list | None = None) -> Scene:
    """Read ``path`` (TOML), apply ``overrides`` (``key=value`` strings) and validate.

    An override that switches a model (``--set link_law.model=mls-shear``) drops the section's
    parameters that the new model does not have (they belonged to the old one); each dropped
    key is reported in ``notes`` (a list to append to), if given."""
    from ..plugins import get_plugins

    path = Path(path)
    source = str(path)
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise SceneError("scene", f"cannot read the scene file: {e.strerror}",
                         value=source) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise SceneError("scene", f"not a text (UTF-8) file: byte {e.start} is "
                         f"{raw[e.start:e.start + 1]!r}; a scene is a TOML file",
                         source=source) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SceneError("scene", f"not valid TOML: {e}", source=source) from None
    switched = []
    for text_override in overrides:
        try:
            if "=" not in text_override:
                raise SceneError("--set", "an override must look like dotted.key=value",
                                 value=text_override)
            key, value = parse_override(text_override)
            try:
                set_dotted(data, key, value)
            except (TypeError, AttributeError, ValueError, IndexError) as e:
                raise SceneError(key, "cannot be set: a part of this path is a value, not a "
                                 f"table or list ({e})") from None
        except SceneError as e:
            raise e.with_source(f"{source} (--set)") from None
        parts = key.split(".")
        if (len(parts) == 2 and parts[0] in MODEL_SECTIONS
                and parts[1] == MODEL_SECTIONS[parts[0]][1]):
            switched.append(parts[0])
    local = [str(path.parent / p) for p in data.get("plugins", []) if isinstance(p, str)]
    if plugins is None:
        plugins = get_plugins(local)
    for section in switched:
        for note in _drop_foreign_parameters(plugins.registry, data, section):
            if notes is not None:
                notes.append(note)
    return scene_from_dict(data, plugins.registry, source=source, base_dir=path.parent)


def _drop_foreign_parameters(registry, data: dict, section: str) -> list[str]:
    """After ``--set SECTION.model=NEW``: remove the keys of ``data[section]`` that NEW does not
    accept; returns one note per removed key (nothing if NEW is unknown: the loader then says
    so with the list of models)."""
    kind, selector, _ = MODEL_SECTIONS[section]
    table = data.get(section)
    if not isinstance(table, dict) or not isinstance(table.get(selector), str):
        return []
    try:
        cls = registry.get(kind, table[selector], f"{section}.{selector}").cls
    except SceneError:
        return []
    accepted = {f.name for f in attrs.fields(cls) if f.init and not f.name.startswith("_")}
    dropped = [k for k in table if k != selector and k not in accepted]
    for k in dropped:
        del table[k]
    return [f"{section}.{k} dropped: {table[selector]!r} has no such parameter (the scene file "
            f"set it for the model the override replaced)" for k in dropped]
