"""A small TOML writer for the study dicts the tests build (tables, arrays of tables, inline tables)."""

import json

__all__ = ["to_toml"]


def _value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{json.dumps(k)} = {_value(x)}" for k, x in v.items()) + " }"
    return repr(v)


def _is_tables(v):
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def to_toml(data):
    """TOML text of ``{section: table or [tables]}``; a list of tables inside a table is ``[[section.key]]``."""
    lines = []
    for key, section in data.items():
        items = section if isinstance(section, list) else [section]
        for item in items:
            lines.append(f"[[{key}]]" if isinstance(section, list) else f"[{key}]")
            lines += [f"{json.dumps(k)} = {_value(v)}" for k, v in item.items() if not _is_tables(v)]
            for k, v in item.items():
                if _is_tables(v):
                    for sub in v:
                        lines.append(f"[[{key}.{k}]]")
                        lines += [f"{json.dumps(a)} = {_value(b)}" for a, b in sub.items()]
    return "\n".join(lines) + "\n"
