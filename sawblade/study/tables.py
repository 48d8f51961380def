"""The checks every table of a study file goes through: known keys, numbers with units, strings, pairs."""

from __future__ import annotations

import difflib
import math
import re

from ..bounds import EXTREME_DECADES, MAX_ITEMS, brief, check_kind
from ..errors import StudyError
from ..units import to_si
from .spec import KEYS, REQUIRED

__all__ = ["check_keys", "section_table", "array_tables", "number_of", "string_of", "flag_of", "pair_of",
           "bare_number", "controller_names", "MODEL_SECTIONS", "EXTREME_DECADES", "overflow_message",
           "check_study"]

#: the sections of a study file its model is built from
MODEL_SECTIONS = ("blade", "material", "operation", "discretisation", "stress", "damping", "guide", "end", "load",
                  "actuator", "sensor", "disturbance")


def check_study(study, name="study"):
    """``study`` if it is a :class:`~sawblade.study.Study`, else a one-line StudyError saying how to get one."""
    return check_kind(name, study, "a Study (sawblade.load_study(path) or sawblade.parse_study(data))", "model",
                      "controllers", "analysis", "source")


def check_keys(table, name, allowed):
    """Raise :class:`StudyError` for the first key of ``table`` not in ``allowed`` (with a suggestion)."""
    for key in table:
        if key not in allowed:
            dotted = f"{name}.{key}" if name else str(key)
            message = f"unknown key {dotted!r} (allowed: {', '.join(allowed)})"
            close = difflib.get_close_matches(str(key), allowed, n=1)
            if close:
                message += f"; did you mean {close[0]!r}?"
            raise StudyError(message)


def section_table(table, name, allowed):
    """``table`` (a section or sub-table, ``{}`` if absent) with its keys checked."""
    if not isinstance(table, dict):
        kind = "an array of tables" if isinstance(table, list) else type(table).__name__
        raise StudyError(f"{name}: expected a table [{name}], got {kind}")
    check_keys(table, name, allowed)
    return table


def array_tables(data, name):
    """The tables of an array ``[[name]]`` with their keys checked, as ``(label, table)``."""
    items = data.get(name, [])
    if isinstance(items, dict):
        raise StudyError(f"{name}: expected an array of tables [[{name}]], got a single table [{name}]")
    if not isinstance(items, list):
        raise StudyError(f"{name} = {brief(items)}: expected an array of tables [[{name}]]")
    if len(items) > MAX_ITEMS:
        raise StudyError(f"[[{name}]]: {len(items)} tables; allowed: at most {MAX_ITEMS}")
    out = []
    for k, table in enumerate(items):
        label = f"{name}[{k}]"
        if not isinstance(table, dict):
            raise StudyError(f"{label} = {brief(table)}: expected a table")
        check_keys(table, label, KEYS[name])
        out.append((label, table))
    return out


def number_of(table, name, key, unit, default=REQUIRED):
    """``table[key]`` in the SI ``unit`` (``default`` when absent; required when none is given)."""
    if key not in table:
        if default is REQUIRED:
            raise StudyError(f"{name}.{key}: missing (required)")
        return default
    return to_si(table[key], unit, f"{name}.{key}")


def string_of(table, name, key, default=REQUIRED):
    """``table[key]``, a string (``default`` when absent; required when none is given)."""
    if key not in table:
        if default is REQUIRED:
            raise StudyError(f"{name}.{key}: missing (required)")
        return default
    value = table[key]
    if not isinstance(value, str):
        raise StudyError(f"{name}.{key} = {brief(value)}: expected a string")
    return value


def flag_of(table, name, key, default):
    """``table[key]``, ``true`` or ``false`` (``default`` when absent)."""
    value = table.get(key, default)
    if not isinstance(value, bool):
        raise StudyError(f"{name}.{key} = {brief(value)}: expected true or false")
    return value


def pair_of(table, name, key, unit):
    """``table[key]``, a pair ``[a, b]`` of values in the SI ``unit``."""
    value = table[key]
    if not isinstance(value, list) or len(value) != 2:
        raise StudyError(f"{name}.{key} = {brief(value)}: expected a pair [a, b]")
    return tuple(to_si(v, unit, f"{name}.{key}[{i}]") for i, v in enumerate(value))


def bare_number(text):
    """A bare number in a range string (``"0:60"``) as a float (SI), anything else (``"250 N"``) as written."""
    if isinstance(text, str):
        try:
            return float(text.strip())
        except ValueError:
            return text.strip()
    return text


def controller_names(value, known, key):
    """``value`` as a tuple of ``[[controller]]`` names, each one of ``known`` and none twice (``key``: in messages)."""
    if not isinstance(value, list) or not all(isinstance(n, str) for n in value):
        raise StudyError(f"{key} = {brief(value)}: expected a list of [[controller]] names")
    for name in value:
        if name not in known:
            raise StudyError(f"{key}: {name!r} is not a [[controller]] name (names: {', '.join(known) or 'none'})")
    if len(set(value)) != len(value):
        raise StudyError(f"{key} = {brief(value)}: a controller is named twice")
    return tuple(value)


def overflow_message(data, error):
    """What a model that overflowed double precision (``error``) is blamed on: the numbers of the study file's
    :data:`MODEL_SECTIONS` (``data``) more than :data:`EXTREME_DECADES` decades from 1, named as in the file
    (``actuator[0].gap = 1e+300``); where none is, the three farthest."""
    found = []

    def walk(node, key):
        if isinstance(node, dict):
            for name, value in node.items():
                walk(value, f"{key}.{name}")
        elif isinstance(node, list):
            for k, value in enumerate(node):
                walk(value, f"{key}[{k}]")
        else:
            number = _magnitude(node)
            if number:
                found.append((abs(math.log10(number)), key, node))

    for section in MODEL_SECTIONS:
        walk(data.get(section), section)
    found.sort(key=lambda entry: -entry[0])
    extreme = [f"{key} = {value:g}" if isinstance(value, (int, float)) else f"{key} = {brief(value)}"
               for decades, key, value in found if decades > EXTREME_DECADES]
    reason = " ".join(str(error.args[-1] if error.args else type(error).__name__).split())[:200]
    if extreme:
        return (f"the model overflows double precision with {', '.join(extreme[:3])} (allowed: magnitudes within "
                f"1e-{EXTREME_DECADES} to 1e+{EXTREME_DECADES}, whose products stay below 1.8e308; {reason})")
    near = ", ".join(f"{key} = {brief(value)}" for _, key, value in found[:3])
    return (f"the model overflows double precision with these magnitudes (the most extreme: {near}; allowed: "
            f"magnitudes whose products stay below 1.8e308; {reason})")


def _magnitude(value):
    """``|value|`` of a number, or of a unit string's number (``"1e300 m"``); None for zero and anything else."""
    if isinstance(value, str):
        match = re.match(r"\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?", value)
        value = float(match.group(0)) if match else None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value == 0:
        return None
    return abs(value)
