"""The ``[controller]`` tables of a study file: every key checked, defaults filled in, SI units."""

from __future__ import annotations

import copy
import difflib
import math
import re

import numpy as np

from ..bounds import HIGHEST_HZ, LOWEST_HZ, MAX_MODES, MAX_ORDER, brief, check_number
from ..errors import StudyError
from ..units import to_si, unit_label
from .tables import EXTREME_DECADES, bare_number, controller_names

__all__ = ["CONTROLLER_KEYS", "ENVELOPE_UNITS", "ENVELOPE_STRUCTURES", "ENVELOPE_OBJECTIVES", "SCHEDULED_DESIGNS",
           "MAX_SCHEDULE_SPEEDS", "controller_settings", "controller_table", "envelope_ranges", "check_mode_counts", "controller_file",
           "check_read", "check_operating_points", "parse_controllers", "file_stem", "OPEN_LOOP"]


#: Keys of ``[controller]`` for each ``kind`` (besides the common ``kind``, ``name``, ``modes``,
#: ``sample_rate``, ``order``, ``reduction`` and ``prewarp``).
CONTROLLER_KEYS = {
    "rate": ("gain", "rolloff", "damping_ratio"),
    "lqg": ("state_weight", "control_weight", "process_noise", "sensor_noise"),
    "h2": ("state_weight", "control_weight", "process_noise", "sensor_noise"),
    "hinf": ("state_weight", "control_weight", "process_noise", "sensor_noise", "factor", "gamma"),
    "hinf_loopshaping": ("W1", "W2", "factor"),
    "envelope": ("order", "objective", "envelope", "start", "structure", "starts", "grid", "seed", "iterations",
                 "demand"),
}

#: The kinds a ``kind = "scheduled"`` controller may design at its grid speeds (observer-based forms).
SCHEDULED_DESIGNS = ("lqg", "h2", "hinf_loopshaping")
#: Most grid speeds of a schedule.
MAX_SCHEDULE_SPEEDS = 25
CONTROLLER_KEYS["scheduled"] = ("on", "at", "design") + tuple(dict.fromkeys(
    key for kind in SCHEDULED_DESIGNS for key in CONTROLLER_KEYS[kind]))


#: The parameters an envelope may range over and their SI units.
ENVELOPE_UNITS = {"speed": "m/s", "tension": "N", "eta": "1", "xi": "1"}
#: ``structure`` values of ``kind = "envelope"`` and the orders each allows.
ENVELOPE_STRUCTURES = ("statespace", "rate", "static")
ENVELOPE_OBJECTIVES = ("peak_gain", "h2", "cutting_load")


_COMMON_KEYS = ("kind", "name", "modes", "sample_rate", "order", "reduction", "prewarp")

#: coefficients of a weight's numerator or denominator
MAX_WEIGHT_COEFFICIENTS = 32


_UNITS = {"gain": "1", "demand": "1", "rolloff": "rad/s", "damping_ratio": "1", "state_weight": "1/m**2",
          "control_weight": "1",
          "process_noise": "N**2*s", "sensor_noise": "1", "factor": "1", "gamma": "1", "sample_rate": "Hz",
          "prewarp": "rad/s"}


_DEFAULTS = {"damping_ratio": 0.7, "state_weight": 1e8, "control_weight": 1.0, "process_noise": 1.0,
             "factor": 1.1}


#: the largest gamma / gamma_min a design may ask for (beyond it the controller is practically zero)
MAX_FACTOR = 100.0


def _number(table, key, low=None, *, low_open=False, required=False, kind=None, high=None):
    name = f"controller.{key}"
    if key not in table:
        if required:
            raise StudyError(f"{name}: missing (required for kind = {kind!r})")
        return None
    value = table[key]
    if isinstance(value, bool):
        raise StudyError(f"{name} = {value!r}: expected a number")
    value = to_si(value, _UNITS[key], name)
    if low is not None or high is not None:
        unit = unit_label(_UNITS[key])
        value = check_number(name, value, -math.inf if low is None else low, math.inf if high is None else high,
                             low_open=low_open, unit=unit if unit != "1" else None)
    # a weight, noise or gain of 1e300 ended the design in a Riccati failure (or overflow) far from its cause
    if value != 0.0 and not 10.0 ** -EXTREME_DECADES <= abs(value) <= 10.0 ** EXTREME_DECADES:
        raise StudyError(f"{name} = {value:g}: its magnitude must lie in [1e-{EXTREME_DECADES}, "
                         f"1e+{EXTREME_DECADES}] (products of such numbers overflow or vanish in the design)")
    return value


def _weight_table(table, key):
    name = f"controller.{key}"
    value = table[key]
    if not isinstance(value, dict) or set(value) - {"num", "den"} or not {"num", "den"} <= set(value):
        raise StudyError(f"{name} = {brief(value)}: expected a transfer function {{ num = [...], den = [...] }} "
                         f"(coefficients in descending powers of s)")
    out = {}
    for part in ("num", "den"):
        coefficients = value[part]
        # each 0 or within EXTREME_DECADES of 1: a leading 1e-320 put a root at -3e320 (inf) and ended the
        # command in a numerical failure, 'Array must not contain infs or NaNs'
        if not isinstance(coefficients, list) or not coefficients or not all(
                isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c)
                and (c == 0 or 10.0 ** -EXTREME_DECADES <= abs(c) <= 10.0 ** EXTREME_DECADES) for c in coefficients):
            raise StudyError(f"{name}.{part} = {brief(coefficients)}: expected a non-empty list of finite numbers, "
                             f"each 0 or of magnitude in [1e-{EXTREME_DECADES}, 1e+{EXTREME_DECADES}]")
        if len(coefficients) > MAX_WEIGHT_COEFFICIENTS:
            raise StudyError(f"{name}.{part}: {len(coefficients)} coefficients; allowed: at most "
                             f"{MAX_WEIGHT_COEFFICIENTS} (a weight of degree {MAX_WEIGHT_COEFFICIENTS - 1})")
        out[part] = [float(c) for c in coefficients]
    den = np.trim_zeros(np.array(out["den"]), "f")
    num = np.trim_zeros(np.array(out["num"]), "f")
    if den.size == 0:
        raise StudyError(f"{name}.den = {out['den']!r}: the denominator is zero")
    if num.size == 0:
        raise StudyError(f"{name}.num = {out['num']!r}: the weight is zero")
    if num.size > den.size:
        raise StudyError(f"{name}: improper (numerator degree {num.size - 1} > denominator degree {den.size - 1})")
    # the rules of sawblade.control.loopshape, checked here so that a bad weight costs nothing (imported here:
    # a study file's error must not wait for scipy, which sawblade.lti loads)
    from ..lti.stability import on_or_right_of_axis, right_of_axis
    from ..lti.statespace import format_eigenvalues

    poles, zeros = np.roots(den), np.roots(num)
    bad = poles[right_of_axis(poles)]
    if bad.size:
        raise StudyError(f"{name}.den = {out['den']!r}: pole(s) at {format_eigenvalues(bad)} in the right half "
                         "plane (allowed: Re <= 0; integral action k (s + a) / s is fine)")
    bad = zeros[on_or_right_of_axis(zeros)]
    if bad.size:
        raise StudyError(f"{name}.num = {out['num']!r}: zero(s) at {format_eigenvalues(bad)}, not minimum phase "
                         "(allowed: Re < 0)")
    return out


def controller_settings(table, source="<study>"):
    """Validate a ``[controller]`` table and fill in the defaults.

    Parameters
    ----------
    table : dict or None
        The table as written (``Study.controller``).
    source : str
        The file it came from, for messages.

    Returns
    -------
    dict
        ``kind`` and every setting of that kind, in SI units: ``gain``
        [command / (sensor unit / s)], ``rolloff`` [rad/s], ``damping_ratio``;
        ``state_weight`` [1/m^2] (on the squared deflection at the sensor points),
        ``control_weight`` [1/command^2], ``process_noise`` [N^2 s] (intensity of
        each disturbance force), ``sensor_noise`` [output^2 s] (``None``: each
        sensor's ``noise``); ``factor``, ``gamma``; ``W1``, ``W2``
        (``{"num", "den"}``); ``modes`` and ``sample_rate`` [Hz] (``None`` when
        not given); ``order`` (states of the reduced controller, ``None``: not
        reduced), ``reduction`` (its method, one of :data:`REDUCTION_METHODS`,
        ``"balanced"`` by default when ``order`` is given, else ``None``) and
        ``prewarp`` [rad/s] (Tustin prewarping frequency, below the Nyquist
        frequency ``pi * sample_rate``; ``None``: none).

    Raises
    ------
    StudyError
        Naming an unknown key, a key the kind does not use, or a value out of range.
    """
    if table is None:
        raise StudyError(f"{source}: no [controller] table (add one with kind = "
                         f"{' | '.join(map(repr, CONTROLLER_KEYS))})")
    if not isinstance(table, dict):
        raise StudyError(f"{source}: controller = {table!r}: expected a table [controller]")
    if "kind" not in table:
        raise StudyError(f"controller.kind: missing in {source} (required: {', '.join(map(repr, CONTROLLER_KEYS))})")
    kind = table["kind"]
    if kind not in CONTROLLER_KEYS:
        raise StudyError(f"controller.kind = {kind!r} in {source}: allowed values are "
                         f"{', '.join(map(repr, CONTROLLER_KEYS))}")
    allowed = _COMMON_KEYS + CONTROLLER_KEYS[kind]
    every = set(_COMMON_KEYS).union(*CONTROLLER_KEYS.values())
    for key in table:
        if key not in every:
            close = difflib.get_close_matches(str(key), sorted(every), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise StudyError(f"controller.{key}: unknown key in {source} (allowed for kind = {kind!r}: "
                             f"{', '.join(allowed)}){hint}")
        if key not in allowed:
            raise StudyError(f"controller.{key}: not used by kind = {kind!r} in {source} (its keys: "
                             f"{', '.join(allowed)})")
    out = {"kind": kind, "name": str(table.get("name", kind))}
    if "modes" in table:
        modes = table["modes"]
        if isinstance(modes, bool) or not isinstance(modes, int) or not 1 <= modes <= MAX_MODES:
            raise StudyError(f"controller.modes = {brief(modes)}: must be an integer >= 1 (allowed range is "
                             f"[1, {MAX_MODES}])")
        out["modes"] = modes
    else:
        out["modes"] = None
    # above a GHz a Tustin step T |A_K| of a blade controller falls towards rounding: 1e300 Hz exported A = I
    out["sample_rate"] = _number(table, "sample_rate", LOWEST_HZ, high=HIGHEST_HZ)
    if kind == "scheduled":
        for key in ("order", "reduction"):
            if key in table:
                raise StudyError(f"controller.{key} = {brief(table[key])}: not used by kind = 'scheduled' (its gains "
                                 "are interpolated in the full design plant's realisation, which a reduced "
                                 "controller does not keep)")
    # for kind = "envelope", order is the fixed order designed for, not an order to reduce to
    out.update(_reduction_and_prewarp({k: v for k, v in table.items() if not (kind == "envelope" and k == "order")},
                                      out["sample_rate"]))
    if kind == "rate":
        gain = _number(table, "gain", required=True, kind=kind)
        if gain == 0.0:
            raise StudyError("controller.gain = 0: rate feedback needs a non-zero gain")
        out["gain"] = gain
        out["rolloff"] = _number(table, "rolloff", 0.0, low_open=True)
        value = _number(table, "damping_ratio", 0.0, low_open=True)
        out["damping_ratio"] = _DEFAULTS["damping_ratio"] if value is None else value
    elif kind in ("lqg", "h2", "hinf"):
        for key, low, strict in (("state_weight", 0.0, True), ("control_weight", 0.0, True),
                                 ("process_noise", 0.0, True)):
            value = _number(table, key, low, low_open=strict)
            out[key] = _DEFAULTS[key] if value is None else value
        if "sensor_noise" in table and isinstance(table["sensor_noise"], list):
            values = table["sensor_noise"]
            if not values:
                raise StudyError("controller.sensor_noise = []: expected a positive number, or a list of them with "
                                 "one per sensor")
            out["sensor_noise"] = [_number({"sensor_noise": v}, "sensor_noise", 0.0, low_open=True) for v in values]
        else:
            out["sensor_noise"] = _number(table, "sensor_noise", 0.0, low_open=True)
        if kind == "hinf":
            value = _number(table, "factor", 1.0, high=MAX_FACTOR)
            out["factor"] = _DEFAULTS["factor"] if value is None else value
            out["gamma"] = _number(table, "gamma", 0.0, low_open=True)
    elif kind == "envelope":
        out.update(_envelope_settings(table))
    elif kind == "scheduled":
        out.update(_scheduled_settings(table, source))
    else:
        value = _number(table, "factor", 1.0, low_open=True, high=MAX_FACTOR)
        out["factor"] = _DEFAULTS["factor"] if value is None else value
        for key in ("W1", "W2"):
            out[key] = _weight_table(table, key) if key in table else None
    return out


def _reduction_and_prewarp(table, sample_rate):
    """``order``, ``reduction`` and ``prewarp`` of a ``[controller]`` (the full order is checked by the design)."""
    order = table.get("order")
    if order is not None and (isinstance(order, bool) or not isinstance(order, int) or not 1 <= order <= MAX_ORDER):
        raise StudyError(f"controller.order = {brief(order)}: must be an integer in [1, {MAX_ORDER}] (and below the "
                         "full order of the controller)")
    reduction = table.get("reduction")
    if reduction is not None:
        from ..control.reduce import REDUCTION_METHODS  # here: reading a study needs no control toolbox

        if reduction not in REDUCTION_METHODS:
            raise StudyError(f"controller.reduction = {reduction!r}: allowed values are "
                             f"{', '.join(map(repr, REDUCTION_METHODS))}")
        if order is None:
            raise StudyError(f"controller.reduction = {reduction!r}: needs controller.order (the reduced order)")
    prewarp = _number(table, "prewarp", 0.0, low_open=True)
    if prewarp is not None:
        if sample_rate is None:
            raise StudyError(f"controller.prewarp = {prewarp:g} rad/s: needs controller.sample_rate (it prewarps "
                             "the Tustin discretisation)")
        nyquist = math.pi * sample_rate
        if prewarp >= nyquist:
            raise StudyError(f"controller.prewarp = {prewarp:g} rad/s: must lie in (0, {nyquist:g}) rad/s (below "
                             f"the Nyquist frequency pi * sample_rate)")
    return {"order": order, "reduction": reduction or ("balanced" if order is not None else None),
            "prewarp": prewarp}


def _integer(table, key, default, low, high=None):
    value = table.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int) or value < low or (high is not None and value > high):
        bound = f"between {low} and {high}" if high is not None else f">= {low}"
        raise StudyError(f"controller.{key} = {value!r}: must be an integer {bound}")
    return value


def envelope_ranges(value, where="controller.envelope"):
    """``{parameter: (low, high)}`` [SI] of an ``envelope = { speed = "0:60", tension = "250 N:350 N" }`` table.

    Each range is ``"low:high"`` (numbers in SI or with units, e.g. ``"0 m/s:60 m/s"``) or ``[low, high]``;
    the parameters are those of :data:`ENVELOPE_UNITS` or a load magnitude ``load.K.value`` (SI).
    """
    if not isinstance(value, dict) or not value:
        raise StudyError(f"{where} = {value!r}: expected a table of ranges, e.g. {{ speed = \"0:60\", "
                         f"tension = \"250:350\" }}")
    out = {}
    for key, text in value.items():
        parts = key.split(".")
        if key in ENVELOPE_UNITS:
            unit = ENVELOPE_UNITS[key]
        elif len(parts) == 3 and parts[0] == "load" and parts[1].isdigit() and parts[2] == "value":
            unit = None
        else:
            close = difflib.get_close_matches(str(key), sorted(ENVELOPE_UNITS), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise StudyError(f"{where}.{key}: not an envelope parameter (allowed: {', '.join(ENVELOPE_UNITS)}, "
                             f"load.K.value){hint}")
        if isinstance(text, str):
            ends = text.split(":")
        elif isinstance(text, list):
            ends = text
        else:
            ends = None
        if ends is None or len(ends) != 2:
            raise StudyError(f"{where}.{key} = {text!r}: expected \"low:high\" or [low, high]")
        name = f"{where}.{key}"
        if unit is None:
            try:
                low, high = (float(e) for e in ends)
            except (TypeError, ValueError):
                raise StudyError(f"{name} = {text!r}: expected two numbers (SI)") from None
        else:
            low, high = (to_si(bare_number(e), unit, name) for e in ends)
        if not (math.isfinite(low) and math.isfinite(high) and low < high):
            raise StudyError(f"{name} = {text!r}: need finite low < high")
        if key == "speed" and low < 0:
            raise StudyError(f"{name} = {text!r}: speeds must be >= 0")
        if key == "tension" and low <= 0:
            raise StudyError(f"{name} = {text!r}: tensions must be > 0")
        out[key] = (low, high)
    return out


def _envelope_settings(table):
    """The keys of ``kind = "envelope"`` (CONFIG.md, "The operating envelope")."""
    structure = table.get("structure", "statespace")
    if structure not in ENVELOPE_STRUCTURES:
        raise StudyError(f"controller.structure = {structure!r}: allowed values are "
                         f"{', '.join(map(repr, ENVELOPE_STRUCTURES))}")
    if structure == "rate":
        if "order" in table and table["order"] != 2:
            raise StudyError(f"controller.order = {table['order']!r}: structure = 'rate' has order 2 per channel")
        order = 2
    elif structure == "static":
        if "order" in table and table["order"] != 0:
            raise StudyError(f"controller.order = {table['order']!r}: structure = 'static' has order 0")
        order = 0
    else:
        if "order" not in table:
            raise StudyError("controller.order: missing (required for kind = 'envelope': 1 to 12)")
        order = _integer(table, "order", None, 1, 12)
    objective = table.get("objective", "peak_gain")
    if objective not in ENVELOPE_OBJECTIVES:
        raise StudyError(f"controller.objective = {objective!r}: allowed values are "
                         f"{', '.join(map(repr, ENVELOPE_OBJECTIVES))}")
    if "envelope" not in table:
        raise StudyError("controller.envelope: missing (required for kind = 'envelope', e.g. "
                         "{ speed = \"0:60\", tension = \"250:350\" })")
    start = table.get("start")
    if start is not None and (not isinstance(start, str) or not start):
        raise StudyError(f"controller.start = {start!r}: expected the name of another [[controller]]")
    if start is not None and start == table.get("name"):
        raise StudyError(f"controller.start = {start!r}: names the controller itself")
    if structure == "rate" and start is None:
        raise StudyError("controller.start: structure = 'rate' needs a start (a [[controller]] of kind = 'rate')")
    ranges = envelope_ranges(table["envelope"])
    if objective == "cutting_load" and (len(ranges) != 1 or not next(iter(ranges)).startswith("load.")):
        raise StudyError(f"controller.envelope = {brief(table['envelope'])}: objective = 'cutting_load' takes one "
                         "range, of a load magnitude (e.g. { \"load.0.value\" = \"0:60000\" }: stable from its "
                         "low end, the limit searched up to its high end)")
    # the command's unit per newton (A/N for a current-driven magnet): a plain number
    demand = _number(table, "demand", 0.0, low_open=True)
    if demand is not None and (objective == "cutting_load" or not math.isfinite(demand)):
        raise StudyError(f"controller.demand = {demand:g}: " + ("not used by objective = 'cutting_load'"
                         if objective == "cutting_load" else "must be finite (allowed range is (0, inf))"))
    return {"order": order, "objective": objective, "envelope": ranges, "demand": demand,

            "start": start, "structure": structure, "starts": _integer(table, "starts", 3, 0, 50),
            "grid": _integer(table, "grid", 3, 2, 9), "seed": _integer(table, "seed", 0, 0),
            "iterations": _integer(table, "iterations", 150, 1, 10000)}


def _scheduled_settings(table, source):
    """The keys of ``kind = "scheduled"`` (CONFIG.md, "The operating envelope") and its design's own."""
    on = table.get("on", "speed")
    if on != "speed":
        raise StudyError(f"controller.on = {brief(on)}: allowed value is 'speed' (the measured band speed)")
    if "design" not in table:
        raise StudyError(f"controller.design: missing (required for kind = 'scheduled': "
                         f"{', '.join(map(repr, SCHEDULED_DESIGNS))})")
    kind = table["design"]
    if kind not in SCHEDULED_DESIGNS:
        raise StudyError(f"controller.design = {brief(kind)}: allowed values are "
                         f"{', '.join(map(repr, SCHEDULED_DESIGNS))} (observer-based designs, whose gains are "
                         "interpolated)")
    if "at" not in table:
        raise StudyError("controller.at: missing (required for kind = 'scheduled': the grid speeds, e.g. "
                         "[0.0, 20.0, 40.0])")
    values = table["at"]
    if not isinstance(values, list) or not 2 <= len(values) <= MAX_SCHEDULE_SPEEDS:
        raise StudyError(f"controller.at = {brief(values)}: expected a list of 2 to {MAX_SCHEDULE_SPEEDS} speeds")
    speeds = []
    for k, value in enumerate(values):
        if isinstance(value, bool):
            raise StudyError(f"controller.at[{k}] = {value!r}: expected a speed")
        speed = to_si(value, "m/s", f"controller.at[{k}]")
        if not (math.isfinite(speed) and speed >= 0.0):
            raise StudyError(f"controller.at[{k}] = {speed:g}: must be a finite speed >= 0 m/s")
        if speeds and speed <= speeds[-1]:
            raise StudyError(f"controller.at[{k}] = {speed:g}: the speeds must increase strictly (after "
                             f"{speeds[-1]:g} m/s)")
        speeds.append(speed)
    for key in table:
        if key in CONTROLLER_KEYS["scheduled"] and key not in ("on", "at", "design") + CONTROLLER_KEYS[kind]:
            raise StudyError(f"controller.{key}: not used by design = {kind!r} in {source} (its keys: "
                             f"{', '.join(CONTROLLER_KEYS[kind])})")
    inner = {key: table[key] for key in CONTROLLER_KEYS[kind] if key in table}
    out = controller_settings(dict(inner, kind=kind), source)
    for key in ("kind", "name", "modes", "sample_rate", "order", "reduction", "prewarp"):
        out.pop(key)
    return dict(out, on="speed", at=speeds, design=kind)


def controller_table(study, name=None):
    """The ``[controller]`` table of a study, or its ``[[controller]]`` of that ``name``.

    Raises
    ------
    StudyError
        When there is no such table.
    """
    if name is None:
        return study.controller
    for table in study.controllers:
        if table.get("name") == name:
            return table
    names = ", ".join(repr(t.get("name")) for t in study.controllers) or "none"
    raise StudyError(f"{study.source}: no [[controller]] named {name!r} (names: {names})")


def check_mode_counts(study):
    """The numbers of modes ``[ramp]`` and the controllers keep, and ``[placement]`` screens, against the model's
    coordinates: refused before
    any section runs or anything is written (else the ramp or a design fails after the sections before it). The
    model is built only where a study gives such a number."""
    placement = study.data.get("placement")
    asks = [("ramp.modes", study.ramp.modes if study.ramp is not None else None),
            ("placement.modes", placement.get("modes") if isinstance(placement, dict) else None)]
    asks += [("controller.modes" if len(study.controllers) == 1 else f"controller[{k}].modes", table.get("modes"))
             for k, table in enumerate(study.controllers)]
    asks = [(key, count) for key, count in asks if isinstance(count, int)]
    size = study.model().size if asks else None
    for key, count in asks:
        if count > size:
            raise StudyError(f"{study.source}: {key} = {count}: the model has only {size} degrees of freedom "
                             f"(allowed range is [1, {size}])")


def file_stem(name):
    """A controller's name as it goes into file names (``K_<stem>.json``): every run of characters other than
    letters, digits, ``_``, ``.`` and ``-`` one ``_``."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def controller_file(name, placement=False):
    """The file a controller named ``name`` is saved in: ``K_<stem>.json`` (:func:`file_stem`), or, for the best
    candidate of a ``[placement]`` of that controller, ``K_placement_<stem>.json``."""
    return f"K_{'placement_' if placement else ''}{file_stem(name)}.json"


#: the loop the report's rows, figures and start-up histories (``startup_open_loop.nc``) give beside the
#: controllers: no controller may take its name, nor one of its file name
OPEN_LOOP = "open loop"


def parse_controllers(value, sensors):
    """The ``[controller]`` tables, each with a unique ``name`` and file name (:func:`file_stem`); ``sensors``:
    the study's number of sensors."""
    if value is None:
        return ()
    tables = [value] if isinstance(value, dict) else value
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        raise StudyError(f"controller = {value!r}: expected a table [controller] or tables [[controller]]")
    out, names = [], set()
    for k, table in enumerate(tables):
        label = "controller" if isinstance(value, dict) else f"controller[{k}]"
        check_read(table, label, sensors)   # the kind before a name defaults to it (kind = "": no name either)
        table = copy.deepcopy(table)
        name = table.setdefault("name", str(table.get("kind", f"controller{k}")))
        if not isinstance(name, str) or not name or len(name) > 64 or not name.isprintable():  # names go in messages
            raise StudyError(f"{label}.name = {brief(name)}: expected a name of 1 to 64 printable characters")
        if file_stem(name) == file_stem(OPEN_LOOP):   # its rows and files would be taken for the open loop's
            raise StudyError(f"{label}.name = {name!r}: names the {OPEN_LOOP} (the loop without a controller, "
                             "which the report shows beside every controller); choose another name")
        if name in names:
            raise StudyError(f"{label}.name = {name!r}: another [[controller]] has this name (names must differ;"
                             " give each a name)")
        same = next((other for other in names if file_stem(other) == file_stem(name)), None)
        if same is not None:   # their K_<name>.json files would overwrite each other
            raise StudyError(f"{label}.name = {name!r}: names the same file as {same!r} ({controller_file(name)}: "
                             "names may differ in letters, digits, '_', '.' and '-', not only in other characters)")
        names.add(name)
        out.append(table)
    for k, start in enumerate(t.get("start") for t in out):  # an envelope's start: another [[controller]] here
        if isinstance(start, str) and start:
            controller_names([start], [t["name"] for t in out], f"controller{'' if len(out) == 1 else [k]}.start")
    return tuple(out)


def check_read(table, label, sensors):
    """What a controller table is checked for as the study is read (``label``: the table in messages,
    ``controller`` or ``controller[K]``; ``sensors``: how many the study has): its ``kind``, where given, a string
    and one of :data:`CONTROLLER_KEYS`; a ``sensor_noise`` list, one entry per sensor."""
    kind = table.get("kind")
    if "kind" in table and not isinstance(kind, str):
        raise StudyError(f"{label}.kind = {kind!r}: expected a string")
    if isinstance(kind, str) and kind not in CONTROLLER_KEYS:
        raise StudyError(f"{label}.kind = {kind!r}: allowed values are {', '.join(map(repr, CONTROLLER_KEYS))}")
    noise = table.get("sensor_noise")
    if "sensor_noise" in CONTROLLER_KEYS.get(kind, ()) and isinstance(noise, list) and len(noise) != sensors:
        raise StudyError(f"{label}.sensor_noise = {brief(noise)}: {len(noise)} entries for {sensors} sensor"
                         f"{'' if sensors == 1 else 's'} (allowed: a positive number, or a list of them with one "
                         "per sensor)")


def check_operating_points(study):
    """The operating points a study's controllers are designed for, held to the ranges of the study file as it is
    read: an envelope's ranges (``speed = "0:1e300"``, ``eta = "0:2"``, ``load.5.value`` of a study with one
    load) and a schedule's grid speeds, each end checked as ``--over`` values are (:meth:`Study.check_values`), so
    that a design never starts from operating points the file itself would refuse."""
    for k, table in enumerate(study.controllers):
        if table.get("kind") not in ("envelope", "scheduled"):
            continue
        many = len(study.controllers) > 1
        label = f"controller[{k}]" if many else "controller"
        settings = controller_settings(table, f"[[controller]] {k} ({table.get('name')!r})" if many else "[controller]")
        if settings["kind"] == "envelope":
            for key, ends in settings["envelope"].items():
                if key.startswith("load.") and key not in study.numeric_parameters():
                    loads = ", ".join(f"load.{i}.value" for i in range(len(study.loads)))
                    raise StudyError(f"{label}.envelope.{key}: not a load of this study (allowed: "
                                     f"{loads or 'none, it has no [[load]]'})")
                study.check_values(key, ends, f"{label}.envelope.{key} = {brief(table['envelope'][key])}")
        else:
            study.check_values("operation.speed", settings["at"], f"{label}.at = {brief(table['at'])}")
