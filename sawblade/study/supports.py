"""What holds the band: ``[[guide]]`` and ``[[end]]`` tables, every key checked.

A guide holds a plate along a line across (part of) its width; an end
condition holds the band at ``x = 0`` or ``x = span`` (``../shared/CONFIG.md``):

```toml
[[end]]
at = 0.0              # or the span, or "both"
model = "elastic"     # "pinned" (default) | "clamped" | "elastic" | "free"
k_T = "5 kN/m"        # elastic: translational spring [N/m] ("inf": w = 0 held)
k_R = "2 N*m/rad"     # elastic: rotational spring [N m/rad] (beams and plates)
```
"""

from __future__ import annotations

import math

from ..blade import GUIDE_ROTATIONS, END_MODELS, End, Guide, check_range
from ..bounds import brief
from ..errors import StudyError
from .spec import GUIDE_MODELS
from .tables import number_of, pair_of, string_of

__all__ = ["parse_guide", "parse_end", "parse_ends", "END_UNITS"]

#: SI units of the end springs
END_UNITS = {"k_T": "N/m", "k_R": "N*m/rad"}


def parse_guide(name, table, blade):
    """One ``[[guide]]`` table as the keyword arguments of :class:`~sawblade.blade.Guide` (SI)."""
    if blade.model != "plate":
        raise StudyError(f"{name}: guides need blade.model = 'plate' (this is {blade.model!r})")
    guide = {"at": number_of(table, name, "at", "m"), "model": string_of(table, name, "model", "constraint")}
    check_range(f"{name}.at", guide["at"], 0.0, blade.span)
    if guide["model"] not in GUIDE_MODELS:
        allowed = ", ".join(map(repr, GUIDE_MODELS))
        raise StudyError(f"{name}.model = {guide['model']!r}: allowed values are {allowed}")
    if "pad" in table:
        y1, y2 = pair_of(table, name, "pad", "m")
        check_range(f"{name}.pad[0]", y1, 0.0, blade.width)
        check_range(f"{name}.pad[1]", y2, 0.0, blade.width)
        if not y1 < y2:
            raise StudyError(f"{name}.pad = [{y1:g}, {y2:g}]: the first must be less than the second")
        guide["pad"] = (y1, y2)
    if "stiffness" in table:
        if guide["model"] != "springs":
            raise StudyError(f"{name}.stiffness: only guides with model = 'springs' have a stiffness")
        guide["stiffness"] = check_range(f"{name}.stiffness", number_of(table, name, "stiffness", "N/m**3"),
                                         0.0, low_open=True)
    if "length" in table:
        if guide["model"] != "springs":
            raise StudyError(f"{name}.length: only guides with model = 'springs' have a pad length")
        guide["length"] = number_of(table, name, "length", "m")
    if "rotation" in table:
        rotation = string_of(table, name, "rotation")
        if rotation not in GUIDE_ROTATIONS:
            raise StudyError(f"{name}.rotation = {rotation!r}: allowed values are "
                             f"{', '.join(map(repr, GUIDE_ROTATIONS))}")
        guide["rotation"] = rotation
    if "k_R" in table:
        if guide.get("rotation") != "elastic":
            raise StudyError(f"{name}.k_R: only a guide with rotation = 'elastic' has a rotational stiffness")
        guide["k_R"] = check_range(f"{name}.k_R", number_of(table, name, "k_R", "N*m/rad"), 0.0)
    elif guide.get("rotation") == "elastic":
        raise StudyError(f"{name}.k_R: missing (required with rotation = 'elastic', in N m/rad)")
    Guide(name=name, **guide).validate_on(blade.span, blade.width)
    return guide


def parse_end(name, table, blade):
    """One ``[[end]]`` table as an :class:`~sawblade.blade.End` (SI), checked against the blade."""
    if "at" not in table:
        raise StudyError(f"{name}.at: missing (required: 0.0, the span ({blade.span:g} m) or \"both\")")
    at = table["at"]
    if at != "both":
        at = number_of(table, name, "at", "m")
        check_range(f"{name}.at", at, 0.0, blade.span)
        if 1e-9 * blade.span < at < blade.span * (1 - 1e-9):
            raise StudyError(f"{name}.at = {at!r}: an end is at 0.0 or at the span ({blade.span!r} m, to 1e-9 of "
                             "it), or \"both\" (a support inside the span is a [[guide]] or a point spring)")
        at = 0.0 if at <= 1e-9 * blade.span else blade.span
    model = string_of(table, name, "model", "pinned")
    if model not in END_MODELS:
        raise StudyError(f"{name}.model = {model!r}: allowed values are {', '.join(map(repr, END_MODELS))}")
    kwargs = {"at": at, "model": model, "name": name}
    for key, unit in END_UNITS.items():
        if key in table:
            if model != "elastic":
                raise StudyError(f"{name}.{key}: only an end with model = 'elastic' has a stiffness "
                                 f"(this one is {model!r})")
            value = table[key]
            if key == "k_R" and value == "inf":
                raise StudyError(f"{name}.k_R = 'inf': a held slope needs model = 'clamped' (w and w_x held); "
                                 "an elastic end's k_R is finite")
            if key == "k_T" and value == "inf":
                kwargs[key] = math.inf
            else:
                kwargs[key] = check_range(f"{name}.{key}", number_of(table, name, key, unit), 0.0)
    if model == "elastic" and not any(key in table for key in END_UNITS):
        raise StudyError(f"{name}: model = 'elastic' needs k_T [N/m] (or \"inf\") and/or k_R [N m/rad]")
    end = End(**kwargs)
    end.validate_on(blade.model, blade.span)
    return end


def parse_ends(items, blade):
    """Every ``[[end]]`` as a tuple of :class:`~sawblade.blade.End`, at most one per end of the span.

    Parameters
    ----------
    items : sequence of (str, dict)
        ``(label, table)`` pairs with their keys checked.
    blade : Blade
    """
    ends = tuple(parse_end(label, table, blade) for label, table in items)
    taken = {}
    for end in ends:
        for side in end.sides(blade.span):
            if side in taken:
                where = "x = 0" if side == 0 else f"x = {blade.span:g} m (the span)"
                raise StudyError(f"{end.name}.at = {brief(end.at)}: the end at {where} is already given by "
                                 f"{taken[side]}")
            taken[side] = end.name
    return ends
