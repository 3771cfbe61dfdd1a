"""A small TOML writer for resolved scenes (tables, arrays of tables, scalars, lists)."""

from __future__ import annotations

import json


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(v) if not isinstance(v, float) else repr(float(v))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):  # nested tables (e.g. the parts of a shape) as inline tables
        return "{" + ", ".join(f"{json.dumps(str(k))} = {_value(x)}" for k, x in v.items()
                               if x is not None) + "}"
    if hasattr(v, "item"):  # numpy scalars
        return _value(v.item())
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def dumps(data: dict) -> str:
    lines, tables = [], []
    for k, v in data.items():
        if isinstance(v, dict):
            tables.append((k, v, False))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            tables.append((k, v, True))
        elif v is not None:
            lines.append(f"{k} = {_value(v)}")
    for k, v, many in tables:
        for item in (v if many else [v]):
            lines.append("")
            lines.append(f"[[{k}]]" if many else f"[{k}]")
            lines.extend(f"{kk} = {_value(vv)}" for kk, vv in item.items() if vv is not None)
    return "\n".join(lines) + "\n"
