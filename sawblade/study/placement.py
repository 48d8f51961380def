"""The ``[placement]`` table of a study file: candidate positions for one collocated actuator-sensor pair.

```toml
[placement]
candidates = [[0.1, 0.02], [0.3, 0.02]]   # positions [m]: x along the span, [x, y] on a plate
pair = 0                                  # the actuator that moves (with the sensor at its position)
controller = "CUT"                        # the [[controller]] (kind = "envelope") whose certified result decides
node_tolerance = 0.05                     # |phi(x)| / max |phi| below which x is on a node of a mode
modes = 4                                 # modes screened (default: those below the converged band)
```
"""

from __future__ import annotations

import math

from ..bounds import MAX_MODES, brief
from ..errors import StudyError
from ..units import to_si
from .controllers import controller_file

__all__ = ["PLACEMENT_KEYS", "MAX_CANDIDATES", "placement_settings"]

PLACEMENT_KEYS = ("candidates", "pair", "controller", "node_tolerance", "modes")
#: At most this many candidates (each is a design).
MAX_CANDIDATES = 64


def _position(value, k, plate, span, width):
    name = f"placement.candidates[{k}]"
    if plate:
        if not isinstance(value, list) or len(value) != 2:
            raise StudyError(f"{name} = {brief(value)}: plates take a point as [x, y] (m)")
        x, y = (to_si(v, "m", f"{name}[{i}]") for i, v in enumerate(value))
        if not (0.0 <= x <= span and 0.0 <= y <= width):
            raise StudyError(f"{name} = [{x:g}, {y:g}] m: must lie on the blade, x in [0, {span:g}] m and y in "
                             f"[0, {width:g}] m")
        return (x, y)
    if isinstance(value, list):
        raise StudyError(f"{name} = {brief(value)}: expected a number, the position x along the span (m)")
    x = to_si(value, "m", name)
    if not 0.0 <= x <= span:
        raise StudyError(f"{name} = {x:g} m: must lie in [0, {span:g}] m")
    return x


def placement_settings(study):
    """The study's ``[placement]`` table checked, in SI, or None without one.

    Returns
    -------
    dict or None
        ``candidates`` (list of ``x`` [m] or ``(x, y)`` [m]), ``pair`` (actuator
        index), ``sensor`` (the index of the sensor at that actuator's position),
        ``controller`` (a name), ``node_tolerance``, ``modes`` (None: those below
        the converged band).

    Raises
    ------
    StudyError
        One line naming the key, its value and what is allowed.
    """
    table = study.data.get("placement")
    if table is None:
        return None
    if not isinstance(table, dict):
        raise StudyError(f"placement = {brief(table)}: expected a table [placement]")
    for key in table:
        if key not in PLACEMENT_KEYS:
            raise StudyError(f"placement.{key}: unknown key (allowed: {', '.join(PLACEMENT_KEYS)})")
    candidates = table.get("candidates")
    if not isinstance(candidates, list) or not 1 <= len(candidates) <= MAX_CANDIDATES:
        raise StudyError(f"placement.candidates = {brief(candidates)}: expected a list of 1 to {MAX_CANDIDATES} "
                         "positions")
    blade = study.blade
    plate = blade.model == "plate"
    points = [_position(v, k, plate, blade.span, blade.width) for k, v in enumerate(candidates)]
    for k, point in enumerate(points):
        if point in points[:k]:   # the same design twice
            raise StudyError(f"placement.candidates[{k}] = {brief(candidates[k])}: placement.candidates"
                             f"[{points.index(point)}] is already there (allowed: each position once)")
    pair = table.get("pair", 0)
    count = len(study.actuators)
    if isinstance(pair, bool) or not isinstance(pair, int) or not 0 <= pair < max(count, 1) or not count:
        raise StudyError(f"placement.pair = {brief(pair)}: must be an actuator index in [0, {count - 1}]"
                         if count else "placement: the study has no [[actuator]] to place")
    at = study.actuators[pair].at
    sensors = [k for k, s in enumerate(study.sensors) if s.at == at]
    if not sensors:
        raise StudyError(f"placement.pair = {pair}: no [[sensor]] at actuator[{pair}]'s position {at!r} (the pair "
                         "placed is collocated)")
    controller = table.get("controller")
    names = [t["name"] for t in study.controllers]
    if controller is None or controller not in names:
        raise StudyError(f"placement.controller = {brief(controller)}: expected the name of a [[controller]] (names: "
                         f"{', '.join(names) or 'none'})")
    kinds = {t["name"]: t.get("kind") for t in study.controllers}
    if kinds[controller] != "envelope":
        raise StudyError(f"placement.controller = {controller!r}: its kind is {kinds[controller]!r}; placement "
                         "compares certified envelope designs (kind = 'envelope')")
    clash = next((name for name in names if controller_file(name) == controller_file(controller, placement=True)), None)
    if clash is not None:   # the placement's best design would overwrite that controller's file, or it the design
        raise StudyError(f"placement.controller = {controller!r}: its best candidate's design is saved as "
                         f"{controller_file(controller, placement=True)}, the file of [[controller]] {clash!r} too; "
                         "rename that controller")
    tolerance = table.get("node_tolerance", 0.05)
    if isinstance(tolerance, bool) or not isinstance(tolerance, (int, float)) or not 0.0 < tolerance < 1.0 \
            or not math.isfinite(tolerance):
        raise StudyError(f"placement.node_tolerance = {brief(tolerance)}: must be a number in (0, 1)")
    modes = table.get("modes")
    if modes is not None and (isinstance(modes, bool) or not isinstance(modes, int) or not 1 <= modes <= MAX_MODES):
        raise StudyError(f"placement.modes = {brief(modes)}: must be an integer in [1, {MAX_MODES}]")
    return {"candidates": points, "pair": pair, "sensor": sensors[0], "controller": controller,
            "node_tolerance": float(tolerance), "modes": modes}
