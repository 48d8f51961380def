"""``[ramp]``: a start-up speed ramp that ``sawblade run`` simulates, open loop and with named controllers.

```toml
[ramp]
speed = "0:40:10"             # START:STOP:SECONDS: m/s, m/s, s (units allowed: "0 m/s:40 m/s:10 s")
hold = 0.0                    # s at the final speed afterwards
controllers = ["classical"]   # [[controller]] names simulated beside the open loop (default: none)
disturbance = "random"        # at every [[disturbance]] point: "impulse" | "sinusoid" | "random"
intensity = 1e-4              # N^2 s, of a random force
modes = 16                    # stationary blade modes kept (default: every coordinate)
```
"""

from __future__ import annotations

import math

from ..bounds import MAX_MODES, MAX_RAMP_SECONDS, brief, check_within_grid
from ..errors import StudyError
from ..units import to_si
from .controllers import controller_settings
from .spec import KEYS, MAX_SEED, RAMP_AMOUNTS, RampSpec, check_ramp_amount, check_ramp_disturbance, integer
from .tables import bare_number, controller_names, number_of, section_table, string_of

__all__ = ["parse_ramp_table"]

#: SI units of the three parts of ``speed``.
_PARTS = (("START", "m/s"), ("STOP", "m/s"), ("SECONDS", "s"))


def _speed(value):
    """``(start, stop, seconds)`` of ``ramp.speed = "START:STOP:SECONDS"``."""
    usage = f"ramp.speed = {brief(value)}: expected \"START:STOP:SECONDS\" (m/s, m/s, s), e.g. \"0:40:10\""
    if not isinstance(value, str) or value.count(":") != 2:
        raise StudyError(usage)
    out = []
    for (name, unit), text in zip(_PARTS, value.split(":")):
        number = to_si(bare_number(text), unit, f"ramp.speed {name}")
        if not math.isfinite(number):
            raise StudyError(f"ramp.speed = {value!r}: {name} must be finite")
        out.append(number)
    start, stop, seconds = out
    if start < 0 or stop < 0:
        raise StudyError(f"ramp.speed = {value!r}: speeds must lie in [0, inf) m/s (the band travels in +x)")
    if not 0 < seconds <= MAX_RAMP_SECONDS:
        raise StudyError(f"ramp.speed = {value!r}: SECONDS = {seconds:g}: allowed range is (0, {MAX_RAMP_SECONDS:g}] s")
    return start, stop, seconds


def _amount(table, key, default):
    """``ramp.KEY`` (``hold``, ``intensity``, ``amplitude``) in SI, in its range of :data:`RAMP_AMOUNTS`."""
    return check_ramp_amount(key, number_of(table, "ramp", key, RAMP_AMOUNTS[key][0], default), table.get(key))


def parse_ramp_table(table, core):
    """The :class:`~sawblade.study.spec.RampSpec` of a ``[ramp]`` table (every key checked, SI).

    Parameters
    ----------
    table : dict
        The ``[ramp]`` table as read.
    core : Study
        The study's blade, transducers and controllers (names checked against them).

    Raises
    ------
    StudyError
        One line naming the key, the value and the allowed range or values.
    """
    table = section_table(table, "ramp", KEYS["ramp"])
    if not core.actuators or not core.sensors:
        raise StudyError("[ramp] needs at least one [[actuator]] and one [[sensor]] (the deflection is recorded "
                         "at the sensors, the command at the actuators)")
    if "speed" not in table:
        raise StudyError("ramp.speed: missing (required, \"START:STOP:SECONDS\", e.g. \"0:40:10\")")
    start, stop, seconds = _speed(table["speed"])
    core.check_values("operation.speed", (start, stop), f"ramp.speed = {brief(table['speed'])}")
    names = controller_names(table.get("controllers", []), [c["name"] for c in core.controllers], "ramp.controllers")
    for controller in core.controllers:   # a schedule is interpolated on the ramp's speed: on its grid only
        if controller["name"] in names and controller.get("kind") == "scheduled":
            grid = controller_settings(controller, f"[[controller]] {controller['name']!r}")["at"]
            check_within_grid(grid, start, stop, f"ramp.speed = {brief(table['speed'])}",
                              f"[[controller]] {controller['name']!r}")
    disturbance = string_of(table, "ramp", "disturbance", None)
    check_ramp_disturbance(disturbance)
    if not core.disturbances:
        raise StudyError("[ramp] needs a [[disturbance]] (the force applied through the ramp)")
    modes = table.get("modes")
    if modes is not None:
        modes = integer("ramp.modes", modes, 1, MAX_MODES)
    title = string_of(table, "ramp", "title", f"Start-up: {start:g} to {stop:g} m/s in {seconds:g} s")
    spec = RampSpec(title=title, start=start, stop=stop, duration=seconds,
                    hold=_amount(table, "hold", 0.0), controllers=names, disturbance=disturbance,
                    intensity=_amount(table, "intensity", 1.0), amplitude=_amount(table, "amplitude", 1.0),
                    modes=modes, seed=integer("ramp.seed", table.get("seed", 0), 0, MAX_SEED))
    kinds = {disturbance} if disturbance is not None else {d.kind for d in core.disturbances}
    for key, kind in (("amplitude", "sinusoid"), ("intensity", "random"), ("seed", "random")):
        if key in table and kind not in kinds:   # it would be ignored
            raise StudyError(f"ramp.{key}: only a {kind} force has it (this ramp applies "
                             f"{' and '.join(map(repr, sorted(kinds)))}; set ramp.disturbance = {kind!r})")
    return spec
