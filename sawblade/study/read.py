"""Reading a study file: bounded in size and nesting before it is parsed.

A study file is at most :data:`~sawblade.bounds.MAX_FILE_BYTES` long and nests its
tables and arrays at most :data:`~sawblade.bounds.MAX_DEPTH` deep; anything else is
refused with a message naming the file and the bound, before the TOML parser (whose
recursion a deeply nested array would exhaust) or any check sees it.
"""

from __future__ import annotations

import re
import sys
import tomllib
from pathlib import Path

from ..bounds import MAX_DEPTH, MAX_FILE_BYTES, brief, read_prefix
from ..errors import StudyError

__all__ = ["read_toml", "check_depth"]


def read_toml(path):
    """The table of a TOML file, bounded in size and depth.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.

    Returns
    -------
    dict

    Raises
    ------
    StudyError
        For a missing or unreadable file, a folder, a file over the size bound,
        text that is not UTF-8 or not TOML, or tables nested too deeply; for a
        path that is not one (None, a number).
    """
    try:
        path = Path(path)
    except TypeError:
        raise StudyError(f"{brief(path)}: expected the path of a study file (a str or os.PathLike)") from None
    try:
        if path.is_dir():
            raise StudyError(f"{path}: is a folder, not a study file")
        raw = read_prefix(path, MAX_FILE_BYTES)
    except FileNotFoundError:
        raise StudyError(f"{path}: no such study file") from None
    except OSError as error:
        raise StudyError(f"{path}: cannot read the study file ({error.strerror or error})") from None
    if len(raw) > MAX_FILE_BYTES:
        raise StudyError(f"{path}: too large for a study file (more than {MAX_FILE_BYTES} bytes; allowed: at most "
                         f"{MAX_FILE_BYTES // 1024} KiB)")
    if b"\0" in raw:
        raise StudyError(f"{path}: not a UTF-8 text file (it holds NUL bytes: a binary file, not TOML)")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as error:
        raise StudyError(f"{path}: not a UTF-8 text file ({error.reason})") from None
    _check_brackets(path, text)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise StudyError(f"{path}: invalid TOML: {_named(text, error)}") from None
    except RecursionError:
        raise StudyError(f"{path}: tables or arrays nested too deeply (allowed: at most {MAX_DEPTH} levels)") from None
    except ValueError:  # an integer of more digits than Python converts (tomllib's int() beyond the limit)
        raise StudyError(f"{path}: {_long_integer(text)}") from None
    check_depth(data, str(path))
    return data


#: a TOML key as written (bare, quoted, dotted)
_KEY = r"""(?:[A-Za-z0-9_-]+|"[^"\n]*"|'[^'\n]*')(?:\s*\.\s*(?:[A-Za-z0-9_-]+|"[^"\n]*"|'[^'\n]*'))*"""
_ASSIGNMENT = re.compile(rf"\s*({_KEY})\s*=")
_HEADER = re.compile(rf"\s*(\[\[?)\s*({_KEY})\s*\]")


def _named(text, error):
    """tomllib's message, with the key where it names none: ``Cannot overwrite a value (at line 3, column 9)``
    gets ``: key 'blade.span' given twice``, read off that line (or the line its value starts on) and the table
    header above it (``load[1].value`` in the second ``[[load]]``)."""
    message = " ".join(str(error).split())
    where = re.search(r"at line (\d+), column \d+", message)
    if not message.startswith("Cannot overwrite a value") or not where:
        return message
    lines = text.splitlines()[:int(where.group(1))]
    key, table, counts = None, None, {}
    for k, line in enumerate(lines):
        header, assignment = _HEADER.match(line), _ASSIGNMENT.match(line)
        if header:
            name = re.sub(r"\s*\.\s*", ".", header.group(2))
            counts[name] = counts.get(name, 0) + 1
            table = f"{name}[{counts[name] - 1}]" if header.group(1) == "[[" else name
            key = table
        elif assignment:
            key = re.sub(r"\s*\.\s*", ".", assignment.group(1))
            key = f"{table}.{key}" if table else key
    if key is None:
        return message
    return f"{message}: key {key!r} given twice (or inside a key that already holds a value)"


def _long_integer(text):
    """What a TOML text with an integer too long for Python's conversion is refused with: its line and length."""
    limit = sys.get_int_max_str_digits()
    match = re.search(rf"[0-9_]{{{limit + 1},}}", text)
    where = f"line {text.count(chr(10), 0, match.start()) + 1}: " if match else ""
    digits = f"of {len(match.group(0).replace('_', ''))} digits" if match else "too long"
    return (f"{where}an integer {digits} (allowed: at most {limit} digits; every range of a study file ends far "
            "below 1e308)")


def _check_brackets(path, text):
    """Refuse inline arrays and tables nested beyond the bound before the parser recurses into them.

    Brackets inside strings and comments are counted too, so this bound is
    loose (four times the depth); :func:`check_depth` applies the exact one.
    """
    depth = deepest = 0
    for char in text:
        if char in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif char in "]}":
            depth = max(depth - 1, 0)
        elif char == "\n":
            depth = 0 if depth <= 2 else depth  # a table header's brackets close on its line
    if deepest > 4 * MAX_DEPTH:
        raise StudyError(f"{path}: tables or arrays nested too deeply (allowed: at most {MAX_DEPTH} levels)")


def check_depth(data, source=None):
    """Raise :class:`StudyError` if tables and arrays in ``data`` nest deeper than the bound.

    ``source`` (a file name) starts the message when given.
    """
    stack = [(data, 1)]
    while stack:
        node, depth = stack.pop()
        if depth > MAX_DEPTH:
            where = "" if source is None else f"{source}: "
            raise StudyError(f"{where}tables or arrays nested too deeply (more than {MAX_DEPTH} levels; "
                             f"allowed: at most {MAX_DEPTH})")
        children = node.values() if isinstance(node, dict) else node if isinstance(node, (list, tuple)) else ()
        stack.extend((child, depth + 1) for child in children if isinstance(child, (dict, list, tuple)))
