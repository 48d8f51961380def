r"""Implementation: discretisation, export and sampled-loop simulation.

Feedback sign
-------------
Controllers are for negative feedback, ``u = -K y``, in continuous and in
discrete time. A discrete controller ``Kd = (A, B, C, D, dt)`` runs as

    x[k+1] = A x[k] + B y[k],    u[k] = -(C x[k] + D y[k]),

with ``y[k]`` the sensor outputs sampled at ``t = k dt`` and ``u[k]`` the
actuator commands held over ``[k dt, (k+1) dt)`` (zero-order hold), with no
computational delay.

Discretisation
--------------
:func:`discretise` uses :func:`control.sample_system`. Tustin's map
``s = (2/T) (z - 1)/(z + 1)`` sends ``s = i w`` to ``z = exp(i w_d T)`` with
``w = (2/T) tan(w_d T / 2)``: the frequency axis is warped. With
``prewarp = w0`` the map becomes ``s = (w0 / tan(w0 T/2)) (z - 1)/(z + 1)``,
so that ``Kd(exp(i w0 T)) = K(i w0)`` exactly.

Sampled-loop simulation
-----------------------
:func:`simulate_sampled` integrates the continuous plant exactly over fine
steps ``h = T / m`` (zero-order-hold discretisation ``exp([[A, B], [0, 0]] h)``,
exact for inputs held constant over each step), updates the controller every
``m`` steps, clips the command to the actuator limits and adds seeded white
sensor noise of two-sided spectral density ``Phi`` (the sensors' ``noise``) as
samples of variance ``Phi / T`` (the average of the noise over a sample period).
"""

from __future__ import annotations

import json
import math
import os
import re
import sys

import numpy as np
import scipy.linalg

from ..bounds import HIGHEST_HZ, LOWEST_HZ, MAX_ENTRY, MAX_ORDER, MAX_TIME_STEPS, brief, check_number, read_bounded
from ..errors import SawbladeWarning, StudyError, warn
from ..files import check_output_file, write_text
from ..lti.statespace import as_statespace, matrices
from .schedule import RULE, ScheduledController, interpolation_weights

__all__ = ["discretise", "discrete_schedule", "discrete_at", "export_json", "load_json", "export_c_header", "simulate_sampled"]

SIGN = "u = -K y"
#: the top-level keys of a K.json (:func:`export_json`)
JSON_KEYS = ("A", "B", "C", "D", "inputs", "outputs", "order", "kind", "settings", "sign", "discrete", "schedule")
#: the keys of its ``"discrete"`` object
DISCRETE_KEYS = ("A", "B", "C", "D", "dt", "method", "prewarp")
#: the ``kind`` of a K.json: a name (the ``[controller]`` kind it was designed as, or a library caller's own)
KIND_PATTERN = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,63}")


def _discrete(Kd, name="Kd"):
    import control as ct

    if isinstance(Kd, ct.TransferFunction):
        Kd = ct.ss(Kd)
    if not isinstance(Kd, ct.StateSpace):
        raise StudyError(f"{name}: expected a discrete-time control.StateSpace, got {type(Kd).__name__}")
    dt = Kd.dt
    if dt is None or dt is True or isinstance(dt, bool) or not float(dt) > 0:
        raise StudyError(f"{name}: expected a discrete-time system with a numeric sample period, got dt = {dt!r} "
                         "(discretise it first)")
    return Kd


def _positive(name, value):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise StudyError(f"{name} = {value!r}: must be a positive number") from None
    if not (value > 0 and math.isfinite(value)):
        raise StudyError(f"{name} = {value!r}: must be a positive finite number")
    return value


# ----------------------------------------------------------------------------------------------
# Discretisation


def discretise(K, sample_rate, method="tustin", prewarp=None):
    """A continuous controller in discrete time.

    Parameters
    ----------
    K : control.StateSpace or control.TransferFunction
        Continuous-time controller (for ``u = -K y``).
    sample_rate : float
        Sample rate ``1 / T`` [Hz].
    method : {"tustin", "zoh"}
        Tustin (bilinear) or zero-order-hold equivalent.
    prewarp : float, optional
        Tustin only: frequency ``w0`` [rad/s], below the Nyquist frequency
        ``pi / T``, at which the discrete response equals the continuous one.

    Returns
    -------
    control.StateSpace
        Discrete-time, ``dt = 1 / sample_rate``, same inputs and outputs, still
        for ``u = -Kd y``.
    """
    import control as ct

    K = as_statespace(K, "K")
    fs = check_number("sample_rate", sample_rate, LOWEST_HZ, HIGHEST_HZ, unit="Hz")
    if method not in ("tustin", "zoh"):
        raise StudyError(f"method = {method!r}: must be 'tustin' or 'zoh'")
    T = 1.0 / fs
    if prewarp is not None:
        prewarp = _check_prewarp("prewarp", _positive("prewarp", prewarp), T, method)
    poles = K.poles()
    if poles.size and np.max(np.abs(poles)) > math.pi * fs:
        warn(f"the controller has poles up to {np.max(np.abs(poles)):.4g} rad/s, above the Nyquist "
             f"frequency {math.pi * fs:.4g} rad/s: the discrete controller will differ much from it",
             SawbladeWarning, stacklevel=2)
    return ct.sample_system(K, T, method="bilinear" if method == "tustin" else "zoh", prewarp_frequency=prewarp)


# ----------------------------------------------------------------------------------------------
# Export


def _listed(M):
    return np.asarray(M, dtype=float).tolist()


def _plain(value, where="settings"):
    """JSON-ready copy (numpy scalars and arrays to Python); raises StudyError on other objects."""
    if isinstance(value, dict):
        return {str(k): _plain(v, f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v, where) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist(), where)
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise StudyError(f"{where}: {type(value).__name__} {value!r} cannot be written to JSON")


def export_json(K, path, kind, settings, sample_rate=None, method="tustin", prewarp=None, schedule=None):
    """Write a controller as ``K.json``.

    Parameters
    ----------
    K : control.StateSpace or control.TransferFunction
        Continuous-time controller, from sensor outputs to actuator commands,
        for ``u = -K y``.
    path : str or os.PathLike
        File to write.
    kind : str
        Design method (``"rate"``, ``"lqg"``, ``"h2"``, ``"hinf"``,
        ``"hinf_loopshaping"``...).
    settings : dict
        The settings it was made with (JSON-serialisable; numpy values allowed).
    sample_rate : float, optional
        [Hz]; if given, the discrete form from :func:`discretise` is added.
    method : {"tustin", "zoh"}
        Discretisation method.
    prewarp : float, optional
        Tustin prewarping frequency [rad/s].
    schedule : ScheduledController, optional
        A speed-scheduled controller (``K`` is then its value at the design
        point): written as ``"schedule"``, :meth:`ScheduledController.to_dict`
        (grid speeds, the design plant's realisation, the gains ``F``, ``L``
        per grid speed, the weights and the interpolation rule), with a sample
        rate also ``"schedule"["discrete"]``: ``{"at", "A", "B", "C", "D",
        "dt", "method", "prewarp", "rule"}``, the discretised controller at
        each grid speed (lists over ``at``).

    Returns
    -------
    dict
        What was written: ``{"A", "B", "C", "D", "inputs", "outputs", "order",
        "kind", "settings", "sign": "u = -K y"}`` and, with a sample rate,
        ``"discrete": {"A", "B", "C", "D", "dt", "method", "prewarp"}``
        (``dt`` [s], ``prewarp`` [rad/s] or null); ``"schedule"`` as above.
    """
    check_output_file("path =", path, "controller")
    K = as_statespace(K, "K")
    _check_kind(kind, "kind")
    if settings is not None and not isinstance(settings, dict):
        raise StudyError(f"settings = {brief(settings)}: expected a dict of the design's settings (or None)")
    if schedule is not None and not isinstance(schedule, ScheduledController):
        raise StudyError(f"schedule = {brief(schedule)}: expected a ScheduledController (or None)")
    A, B, C, D = matrices(K)
    data = {"A": _listed(A), "B": _listed(B), "C": _listed(C), "D": _listed(D),
            "inputs": list(K.input_labels), "outputs": list(K.output_labels), "order": int(A.shape[0]),
            "kind": kind, "settings": _plain(dict(settings or {})), "sign": SIGN}
    if sample_rate is not None:
        Kd = discretise(K, sample_rate, method, prewarp)
        Ad, Bd, Cd, Dd = matrices(Kd, "Kd", continuous=False)
        data["discrete"] = {"A": _listed(Ad), "B": _listed(Bd), "C": _listed(Cd), "D": _listed(Dd),
                            "dt": float(Kd.dt), "method": method,
                            "prewarp": None if prewarp is None else float(prewarp)}
    if schedule is not None:
        data["schedule"] = schedule.to_dict()
        if sample_rate is not None:
            table = discrete_schedule(schedule, sample_rate, method, prewarp)
            blocks = [matrices(Kd, "Kd", continuous=False) for Kd in table]
            data["schedule"]["discrete"] = dict(
                {key: [_listed(b[k]) for b in blocks] for k, key in enumerate("ABCD")},
                at=[float(c) for c in schedule.speeds], dt=float(table[0].dt), method=method,
                prewarp=None if prewarp is None else float(prewarp), rule=RULE)
    write_text(path, json.dumps(data, indent=1) + "\n")
    return data


def discrete_schedule(schedule, sample_rate, method="tustin", prewarp=None):
    """The scheduled controller discretised at each grid speed: a list of discrete ``control.StateSpace``.

    Implemented by interpolating their matrices on the measured speed (:data:`RULE`): at a grid speed this is
    the discretised ``K(c_i)``; between grid speeds it differs from discretising ``K(c)`` by second order in the
    step (the states of every entry are the same coordinates).
    """
    return [discretise(schedule(c), sample_rate, method, prewarp) for c in schedule.speeds]


def discrete_at(table, speeds, speed):
    """The discrete controller a scheduled header runs at a measured speed: ``table`` interpolated by :data:`RULE`.

    Parameters
    ----------
    table : sequence of control.StateSpace
        Discrete controllers at the grid ``speeds`` [m/s] (e.g. :func:`discrete_schedule`).
    speed : float
        The measured speed [m/s].

    Returns
    -------
    control.StateSpace
        Discrete time, the table's ``dt``, for ``u[k] = -Kd y[k]``.
    """
    import control as ct

    i, s = interpolation_weights(speeds, float(speed))
    lo, hi = (matrices(_discrete(table[k]), "Kd", continuous=False) for k in (i, i + 1))
    return ct.ss(*((1 - s) * a + s * b for a, b in zip(lo, hi)), table[i].dt, inputs=list(table[i].input_labels),
                 outputs=list(table[i].output_labels))


def _read_matrices(block, where):
    if not isinstance(block, dict):
        raise StudyError(f"{where}: expected a JSON object with A, B, C, D")
    arrays = {}
    for key in "ABCD":
        if key not in block:
            raise StudyError(f"{where}: {key} missing (a controller needs A, B, C and D)")
        value = np.array(block[key], dtype=object) if isinstance(block[key], list) else None
        if value is None or value.ndim != 2 and not (value.ndim == 1 and value.size == 0):
            raise StudyError(f"{where}: {key} must be a matrix (a list of rows of numbers)")
        if value.size and not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value.flat):
            raise StudyError(f"{where}: {key} has an entry that is not a number")
        large = next((v for v in value.flat if not abs(v) <= MAX_ENTRY), None)
        if large is not None:
            shown = f"{large:.6g}" if isinstance(large, float) or large.bit_length() < 1000 else "above 1e300"
            raise StudyError(f"{where}: {key} has an entry {shown} (allowed: finite numbers of magnitude at most "
                             f"{MAX_ENTRY:g})")
        value = value.astype(float).reshape(value.shape if value.ndim == 2 else (0, 0))
        if not np.all(np.isfinite(value)):
            raise StudyError(f"{where}: {key} has a NaN or infinite entry (allowed: finite numbers)")
        arrays[key] = value
    A, B, C, D = (arrays[k] for k in "ABCD")
    n = A.shape[0] if A.size else 0
    if n > MAX_ORDER:
        raise StudyError(f"{where}: order {n}; allowed: at most {MAX_ORDER} states")
    p, m = D.shape
    # an empty list stands for a matrix without entries (a static controller's A, B, C), never for zeros
    A, B, C = (np.zeros(shape) if not x.size and 0 in shape else x
               for x, shape in ((A, (n, n)), (B, (n, m)), (C, (p, n))))
    for key, x, shape in (("A", A, (n, n)), ("B", B, (n, m)), ("C", C, (p, n))):
        if x.shape != shape:
            raise StudyError(f"{where}: {key} is {x.shape[0]} x {x.shape[1]}, expected {shape[0]} x {shape[1]} "
                             f"(A n x n, B n x m, C p x n, D p x m with D {p} x {m})")
    return A, B, C, D


def _reject_constant(name):
    raise ValueError(f"{name} is not a finite number")


class _Refused(ValueError):
    """A JSON value refused with its own message (a key given twice, an integer too long)."""


def _parse_int(text):
    """A JSON integer as a number; one of more digits than Python converts is refused with its length (before:
    Python's own text on its digit limit, which named neither what was wrong nor the allowed form)."""
    digits, limit = len(text.lstrip("-")), sys.get_int_max_str_digits()
    if digits > limit:
        raise _Refused(f"an integer of {digits} digits (allowed: at most {limit} digits; each entry a finite number "
                       f"of magnitude at most {MAX_ENTRY:g})")
    return int(text)


def _unique_keys(pairs):
    """A JSON object's pairs as a dict; a key given twice is refused (the second would silently win)."""
    data = {}
    for key, value in pairs:
        if key in data:
            raise _Refused(f"key {key!r} given twice (each key once)")
        data[key] = value
    return data


def _check_kind(kind, where):
    """A controller's ``kind``: a name of at most 64 letters, digits and underscores (``"hinf_loopshaping"``);
    it labels the saved grids and reports an analysis makes, so it holds no spaces, lines or markup."""
    if not isinstance(kind, str) or not KIND_PATTERN.fullmatch(kind):
        raise StudyError(f"{where} = {brief(kind)}: expected a name of 1 to 64 letters, digits and underscores "
                         "starting with a letter (the [controller] kind: 'rate', 'lqg', 'hinf_loopshaping', ...)")


def _check_prewarp(where, prewarp, dt, method):
    """``prewarp`` [rad/s] of a Tustin map of sample period ``dt``: below the Nyquist frequency ``pi / dt``, where
    ``tan(w0 dt / 2)`` is finite and positive (above it the map is not the one ``discretise`` makes)."""
    if method != "tustin":
        raise StudyError(f"{where} = {prewarp:g} rad/s: only for method 'tustin' (this one is {method!r})")
    if prewarp >= math.pi / dt:
        raise StudyError(f"{where} = {prewarp:g} rad/s: must lie below the Nyquist frequency "
                         f"pi * sample_rate = {math.pi / dt:g} rad/s")
    return prewarp


def _json_positive(where, value, unit="seconds"):
    """A positive finite number of a K.json (``dt`` [s], ``prewarp`` [rad/s]): not a string, not true."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise StudyError(f"{where} = {brief(value)}: expected a positive number of {unit}")
    return _positive(where, value)


def _json_dt(where, value):
    """A K.json's sample time ``dt`` [s]: positive, the period of a sample rate a study may ask for
    (``controller.sample_rate`` from :data:`~sawblade.bounds.LOWEST_HZ` to :data:`~sawblade.bounds.HIGHEST_HZ`)."""
    dt = _json_positive(where, value)
    if not 1.0 / HIGHEST_HZ <= dt <= 1.0 / LOWEST_HZ:
        raise StudyError(f"{where} = {dt:g} s: allowed range is [{1.0 / HIGHEST_HZ:g}, {1.0 / LOWEST_HZ:g}] s "
                         f"(sample rates from {LOWEST_HZ:g} to {HIGHEST_HZ:g} Hz)")
    return dt


def _check_sample_rate(settings, dt, where, path):
    """A K.json's discrete ``dt`` [s] is the period of the sample rate [Hz] its settings record, where they record
    one (an edited file whose two disagree would run the loop at a rate it was not discretised for)."""
    rate = settings.get("sample_rate") if isinstance(settings, dict) else None
    if rate is None:
        return
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not rate > 0:
        raise StudyError(f"{path}: settings.sample_rate = {brief(rate)}: expected a positive "
                         "number of Hz")
    if abs(dt * rate - 1.0) > 1e-9:
        raise StudyError(f"{where} = {dt:g} s, but settings.sample_rate = {rate:g} Hz (a period of {1.0 / rate:g} s): "
                         "the two must agree")


def _discrete_settings(block, where, keys=DISCRETE_KEYS):
    """The keys of a K.json's ``"discrete"`` object (``keys``: those it may have; a schedule's also ``at`` and
    ``rule``) besides its matrices: none unknown, ``method`` and ``prewarp`` as :func:`export_json` writes them."""
    if not isinstance(block, dict):
        raise StudyError(f"{where}: expected a JSON object with A, B, C, D and dt")
    unknown = sorted(set(block) - set(keys))
    if unknown:
        raise StudyError(f"{where}: unknown key {unknown[0]!r} (allowed: {', '.join(keys)})")
    if block.get("method", "tustin") not in ("tustin", "zoh"):
        raise StudyError(f"{where}.method = {brief(block.get('method'))}: allowed values are 'tustin', 'zoh'")
    if block.get("prewarp") is not None:
        _check_prewarp(f"{where}.prewarp", _json_positive(f"{where}.prewarp", block["prewarp"], "rad/s"),
                       _json_dt(f"{where}.dt", block.get("dt")), block.get("method", "tustin"))


def load_json(path):
    """Read a ``K.json`` written by :func:`export_json`.

    Returns
    -------
    dict
        The file's content, with ``"K"`` (continuous ``control.StateSpace``)
        and, if present, ``"Kd"`` (discrete) added; both for ``u = -K y``.
        A scheduled controller's file also gets ``"scheduled"`` (a
        :class:`~sawblade.control.schedule.ScheduledController`) and, if
        discretised, ``"Kd_schedule"`` (one discrete system per grid speed).

    Raises
    ------
    StudyError
        For a file that is missing, a folder, over :data:`~sawblade.bounds.MAX_DATA_BYTES`,
        not UTF-8 JSON, not an object, with NaN or infinite entries, or with matrices of
        inconsistent sizes.
    """
    import control as ct

    raw = read_bounded(path, "controller file (K.json)")   # first: it refuses a path that is not one
    path = os.fspath(path)
    try:
        data = json.loads(raw.decode("utf-8"), parse_constant=_reject_constant, object_pairs_hook=_unique_keys,
                          parse_int=_parse_int)
    except UnicodeDecodeError:
        raise StudyError(f"{path}: not a text file (a controller file is UTF-8 JSON, as written by "
                         "'sawblade design --out')") from None
    except json.JSONDecodeError as exc:
        raise StudyError(f"{path}: not valid JSON ({exc})") from None
    except _Refused as exc:
        raise StudyError(f"{path}: {exc}") from None
    except ValueError as exc:
        raise StudyError(f"{path}: {exc} (allowed: finite numbers; NaN and Infinity are not)") from None
    except RecursionError:
        raise StudyError(f"{path}: not valid JSON (nested too deeply)") from None
    if not isinstance(data, dict):
        raise StudyError(f"{path}: expected a JSON object {{\"A\", \"B\", \"C\", \"D\", ...}}, got "
                         f"{type(data).__name__}")
    unknown = sorted(set(data) - set(JSON_KEYS))
    if unknown:
        raise StudyError(f"{path}: unknown key {unknown[0]!r} (allowed: {', '.join(JSON_KEYS)})")
    if data.get("sign", SIGN) != SIGN:
        raise StudyError(f"{path}: sign = {data.get('sign')!r}, expected {SIGN!r}")
    for key, kind, expected in (("kind", str, "a string"), ("settings", dict, "a JSON object")):
        if key in data and not isinstance(data[key], kind):
            raise StudyError(f"{path}: {key} = {brief(data[key])}: expected {expected}")
    if "kind" in data:
        _check_kind(data["kind"], f"{path}: kind")
    A, B, C, D = _read_matrices(data, path)
    if "order" in data and data["order"] != A.shape[0]:
        raise StudyError(f"{path}: order = {brief(data['order'])}, but A is {A.shape[0]} x {A.shape[0]} "
                         "(the order is the number of states)")
    names = {}
    for key, size in (("inputs", D.shape[1]), ("outputs", D.shape[0])):
        if key in data:
            labels = data[key]
            if not isinstance(labels, list) or len(labels) != size or not all(isinstance(x, str) for x in labels) \
                    or len(set(labels)) != size:
                raise StudyError(f"{path}: {key} must be a list of {size} different names (one per "
                                 f"{'column' if key == 'inputs' else 'row'} of D)")
            names[key] = labels
    data["K"] = ct.ss(A, B, C, D, **names)
    if "discrete" in data:
        where = f"{path}: discrete"
        _discrete_settings(data["discrete"], where)
        Ad, Bd, Cd, Dd = _read_matrices(data["discrete"], where)
        if Dd.shape != D.shape:
            raise StudyError(f"{where}: D is {Dd.shape[0]} x {Dd.shape[1]}, but the continuous D is "
                             f"{D.shape[0]} x {D.shape[1]}")
        dt = _json_dt(f"{where}.dt", data["discrete"].get("dt"))
        _check_sample_rate(data.get("settings"), dt, f"{where}.dt", path)
        data["Kd"] = ct.ss(Ad, Bd, Cd, Dd, dt, **names)
    if "schedule" in data:
        where = f"{path}: schedule"
        data["scheduled"] = ScheduledController.from_dict(data["schedule"], where, names.get("inputs", ()),
                                                          names.get("outputs", ()))
        table = data["schedule"].get("discrete")
        if table is not None:
            if not isinstance(table, dict) or not all(isinstance(table.get(k), list) and
                                                      len(table[k]) == data["scheduled"].speeds.size for k in "ABCD"):
                raise StudyError(f"{where}.discrete: expected A, B, C, D, each a list with one matrix per grid speed")
            _discrete_settings(table, f"{where}.discrete", DISCRETE_KEYS + ("at", "rule"))
            if table.get("at", data["schedule"]["at"]) != data["schedule"]["at"] or table.get("rule", RULE) != RULE:
                raise StudyError(f"{where}.discrete: its at and rule must be the schedule's own (at = "
                                 f"{brief(data['schedule']['at'])}, the rule sawblade writes)")
            dt = _json_dt(f"{where}.discrete.dt", table.get("dt"))
            _check_sample_rate(data.get("settings"), dt, f"{where}.discrete.dt", path)
            data["Kd_schedule"] = [ct.ss(*_read_matrices({k: table[k][i] for k in "ABCD"}, f"{where}.discrete[{i}]"),
                                         dt, **names) for i in range(data["scheduled"].speeds.size)]
    return data


def _c_array(values, indent="    ", per_line=4):
    flat = [repr(float(v)) for v in np.ravel(values)] or ["0.0"]
    lines = [", ".join(flat[i:i + per_line]) for i in range(0, len(flat), per_line)]
    return "{\n" + ",\n".join(indent + line for line in lines) + "\n}"


def export_c_header(Kd, path, name="sawblade_controller", speeds=None):
    """Write a discrete controller, or a table of them on a speed grid, as a self-contained C99 header.

    Parameters
    ----------
    Kd : control.StateSpace or sequence of control.StateSpace
        Discrete-time controller (numeric ``dt``), for ``u = -Kd y``; with
        ``speeds``, one per grid speed (one order and sample period), e.g.
        :func:`discrete_schedule`.
    path : str or os.PathLike
        Header file to write.
    name : str
        C identifier prefix of everything the header defines.
    speeds : sequence of float, optional
        The grid speeds [m/s], strictly increasing, of a scheduled controller.

    Returns
    -------
    str
        The header text.

    Notes
    -----
    The header defines ``NAME_NX``, ``NAME_NY``, ``NAME_NU`` (states, inputs =
    sensor outputs, outputs = actuator commands) and ``NAME_DT`` [s], the
    row-major coefficient arrays ``static const double NAME_A[]``, ``NAME_B``,
    ``NAME_C``, ``NAME_D`` (one-element dummies where a dimension is 0) and

        static inline void NAME_step(double x[NAME_NX], const double y[NAME_NY],
                                     double u[NAME_NU]);

    which, once per sample, computes ``u = -(C x + D y)`` from the current state
    and then updates ``x <- A x + B y`` in place. Start with ``x`` all zeros.
    A scheduled header also defines ``NAME_NS`` and ``NAME_SPEEDS[NAME_NS]``
    [m/s], holds the matrices of every grid speed one after the other
    (``NAME_A[k * NAME_NX * NAME_NX + ...]`` at speed ``k``), and its
    ``NAME_step(x, y, speed, u)`` takes the measured speed [m/s] and
    interpolates every entry by :data:`~sawblade.control.schedule.RULE`
    (stated in the header's comment).
    """
    table = list(Kd) if speeds is not None else [Kd]
    if not table:
        raise StudyError("Kd: an empty table of controllers")
    table = [_discrete(K, f"Kd[{k}]" if speeds is not None else "Kd") for k, K in enumerate(table)]
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise StudyError(f"name = {name!r}: must be a C identifier")
    blocks = [matrices(K, "Kd", continuous=False) for K in table]
    A, B, C, D = blocks[0]
    nx, ny, nu = A.shape[0], D.shape[1], D.shape[0]
    dt = float(table[0].dt)
    if speeds is not None:
        speeds = np.asarray(speeds, dtype=float)
        if speeds.shape != (len(table),) or np.any(np.diff(speeds) <= 0) or not np.all(np.isfinite(speeds)):
            raise StudyError(f"speeds = {speeds.tolist()!r}: need one strictly increasing finite speed per controller "
                             f"({len(table)})")
        if any(b[0].shape != A.shape or b[3].shape != D.shape for b in blocks) or any(
                not math.isclose(float(K.dt), dt) for K in table):
            raise StudyError("Kd: the scheduled controllers need one order, one size and one sample period")
    check_output_file("path =", path, "header")
    ns = len(table)
    up = name.upper()
    stacked = [np.concatenate([np.ravel(b[k]) for b in blocks]) for k in range(4)]
    if speeds is None:
        what, signature, rule = "discrete-time controller", "const double *y, double *u", ""
        coefficient = {M: f"{name}_{M}[{{i}}]" for M in "ABCD"}
        setup = ""
    else:
        what = f"speed-scheduled discrete-time controller ({ns} grid speeds)"
        signature = "const double *y, double speed, double *u"
        rule = (f" *\n * Scheduled on the measured band speed [m/s], {name}_SPEEDS: every entry of A, B, C, D is\n"
                f" * {RULE}.\n")
        sizes = {"A": nx * nx, "B": nx * ny, "C": nu * nx, "D": nu * ny}
        coefficient = {M: f"(w0 * {name}_{M}[k * {sizes[M]} + {{i}}] + w1 * {name}_{M}[(k + 1) * {sizes[M]} + {{i}}])"
                       for M in "ABCD"}
        setup = (f"    int k = 0;\n    double w0, w1;\n"
                 f"    while (k < {up}_NS - 2 && speed >= {name}_SPEEDS[k + 1]) ++k;\n"
                 f"    w1 = (speed - {name}_SPEEDS[k]) / ({name}_SPEEDS[k + 1] - {name}_SPEEDS[k]);\n"
                 f"    if (w1 < 0.0) w1 = 0.0;\n    if (w1 > 1.0) w1 = 1.0;\n    w0 = 1.0 - w1;\n")
    grid = "" if speeds is None else (f"#define {up}_NS {ns}\n"
                                      f"static const double {name}_SPEEDS[{ns}] = {_c_array(speeds)};\n")
    text = f"""/*
 * {name}: {what} generated by sawblade.
 *
 * Negative feedback, once every {up}_DT seconds ({1.0 / dt:.10g} Hz):
 *
 *     u[k]   = -(C x[k] + D y[k])
 *     x[k+1] =   A x[k] + B y[k]
 *
 * y: the {ny} sensor output(s) sampled at t = k dt (sensor units, e.g. m);
 * u: the {nu} actuator command(s) (N, A or V), held until the next sample;
 * x: the {nx} controller state(s), zero at start.
 * Matrices are row major: A[i * {up}_NX + j] is A(i, j).
{rule} * Sensor inputs:    {", ".join(map(str, table[0].input_labels))}
 * Actuator outputs: {", ".join(map(str, table[0].output_labels))}
 */
#ifndef {up}_H
#define {up}_H

#define {up}_NX {nx}
#define {up}_NY {ny}
#define {up}_NU {nu}
#define {up}_DT {dt!r}
{grid}
static const double {name}_A[{max(ns * nx * nx, 1)}] = {_c_array(stacked[0])};
static const double {name}_B[{max(ns * nx * ny, 1)}] = {_c_array(stacked[1])};
static const double {name}_C[{max(ns * nu * nx, 1)}] = {_c_array(stacked[2])};
static const double {name}_D[{max(ns * nu * ny, 1)}] = {_c_array(stacked[3])};

/* One sample: u = -(C x + D y), then x <- A x + B y (x updated in place). */
static inline void {name}_step(double *x, {signature})
{{
    double next[{up}_NX > 0 ? {up}_NX : 1];
    int i, j;
{setup}    for (i = 0; i < {up}_NU; ++i) {{
        double acc = 0.0;
        for (j = 0; j < {up}_NX; ++j) acc += {coefficient["C"].format(i=f"i * {up}_NX + j")} * x[j];
        for (j = 0; j < {up}_NY; ++j) acc += {coefficient["D"].format(i=f"i * {up}_NY + j")} * y[j];
        u[i] = -acc;
    }}
    for (i = 0; i < {up}_NX; ++i) {{
        double acc = 0.0;
        for (j = 0; j < {up}_NX; ++j) acc += {coefficient["A"].format(i=f"i * {up}_NX + j")} * x[j];
        for (j = 0; j < {up}_NY; ++j) acc += {coefficient["B"].format(i=f"i * {up}_NY + j")} * y[j];
        next[i] = acc;
    }}
    for (i = 0; i < {up}_NX; ++i) x[i] = next[i];
}}

#endif /* {up}_H */
"""
    write_text(path, text)
    return text


# ----------------------------------------------------------------------------------------------
# Sampled-loop simulation


def _per_channel(name, value, size):
    values = np.broadcast_to(np.asarray(value, dtype=float), (size,)).copy() if np.ndim(value) == 0 else \
        np.asarray(value, dtype=float).ravel()
    if values.size != size:
        raise StudyError(f"{name}: expected 1 or {size} values, got {values.size}")
    return values


def _actuator_limit(actuator):
    """Command limit and command unit of one actuator."""
    from ..transducers import linearise_electromagnet

    if actuator.model in ("force", "second_order"):
        return actuator.force_limit, "N"
    k_i, _ = linearise_electromagnet(actuator.force_constant, actuator.bias_current, actuator.gap,
                                     actuator.arrangement)
    if actuator.drive == "current":
        return min(actuator.current_limit, actuator.force_limit / k_i), "A"
    if math.isfinite(actuator.current_limit) or math.isfinite(actuator.force_limit):
        warn(f"{actuator.name}: a voltage-driven magnet's current or force limit is not applied to its "
             "voltage command in simulate_sampled", SawbladeWarning, stacklevel=3)
    return math.inf, "V"


def _sensor_unit(sensor):
    base = "m" if sensor.measures == "position" else "m/s"
    return base if sensor.gain == 1.0 else f"{sensor.gain:g} x {base}"


def _zoh(A, B, h):
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A, B
    E = scipy.linalg.expm(M * h)
    return E[:n, :n], E[:n, n:]


def simulate_sampled(model_or_plant, Kd, duration, dt_sim=None, disturbance=None, noise_seed=None,
                     force_limit=None, x0=None, noise_intensity=None, **parameters):
    """Time simulation of the continuous plant under a sampled controller.

    Parameters
    ----------
    model_or_plant : ParametricSystem or control.StateSpace
        A blade model with actuators and sensors (its plant from
        :func:`sawblade.plant.plant` at ``parameters``; actuator limits and
        sensor noise taken from it), or a continuous plant.
    Kd : control.StateSpace
        Discrete controller (numeric ``dt = T``), for ``u = -Kd y``.
    duration : float
        Simulated time [s]; rounded to a whole number of sample periods.
    dt_sim : float, optional
        Fine integration step [s]; must divide ``T`` (within 1e-9). Default:
        ``T / m`` with ``m`` the smallest integer giving at least 20 steps per
        period of the plant's fastest pole.
    disturbance : callable or array_like, optional
        Added to the (clipped) commands at the plant inputs, in command units (a
        force [N] for force actuators): ``disturbance(t) -> (nu,)`` evaluated at
        the start of each fine step, or samples of shape ``(steps,)`` or
        ``(steps, nu)`` on the fine grid (``steps = number of fine steps``),
        each held over its step.
    noise_seed : int or numpy.random.Generator, optional
        Seed of the sensor noise; the same seed gives the same noise.
    force_limit : float or sequence, optional
        Command limit per actuator [command units], replacing the actuators'
        ``force_limit`` / ``current_limit`` (for a current-driven magnet the
        tighter of ``current_limit`` and ``force_limit / k_i``).
    x0 : array_like, optional
        Initial plant state (the controller starts at zero).
    noise_intensity : float or sequence, optional
        Two-sided spectral density of each sensor's noise [unit^2 s],
        replacing the sensors' ``noise``.
    **parameters : float
        Operating point for a model (``speed``, ``tension``...).

    Returns
    -------
    xarray.Dataset
        Coordinates ``time`` [s] (the fine grid, ``0 ... N T``), ``sensor`` and
        ``actuator`` (the plant's output and input names). Variables:
        ``outputs`` (time, sensor): plant outputs without noise;
        ``measurements`` (time, sensor): the noisy samples the controller saw,
        held over each period; ``commands`` (time, actuator): the applied
        (clipped) commands, held; ``requested`` (time, actuator): the
        controller's commands before clipping; ``disturbance`` (time, actuator).
        Attributes: ``sample_period`` [s], ``dt_sim`` [s], ``substeps``,
        ``limits``, ``noise_intensity``, ``saturated`` (whether any command was
        clipped), ``sign`` ``"u = -K y"``.
    """
    import xarray as xr

    Kd = _discrete(Kd)
    if hasattr(model_or_plant, "actuators") and hasattr(model_or_plant, "sensors"):
        from ..plant import plant as make_plant

        P = make_plant(model_or_plant, **parameters)
        actuators, sensors = list(model_or_plant.actuators), list(model_or_plant.sensors)
    else:
        if parameters:
            raise StudyError(f"operating-point parameters {sorted(parameters)} need a model, not a plant")
        P = as_statespace(model_or_plant, "plant")
        actuators, sensors = None, None
    A, B, C, D = matrices(P)
    Ak, Bk, Ck, Dk = matrices(Kd, "Kd", continuous=False)
    n, nu, ny = A.shape[0], B.shape[1], C.shape[0]
    if Dk.shape != (nu, ny):
        raise StudyError(f"Kd: expected {ny} inputs and {nu} outputs for a plant with {nu} inputs and {ny} "
                         f"outputs, got {Dk.shape[1]} inputs and {Dk.shape[0]} outputs")
    if np.any(D) and np.any(Dk):
        raise StudyError("simulate_sampled: plant and controller both have feedthrough (an algebraic loop at "
                         "each sample)")
    T = float(Kd.dt)
    duration = _positive("duration", duration)
    periods = int(round(duration / T))
    if periods < 1:
        raise StudyError(f"duration = {duration:g} s: shorter than one sample period {T:g} s")
    if dt_sim is None:
        poles = np.linalg.eigvals(A) if n else np.zeros(0)
        fastest = float(np.max(np.abs(poles))) if poles.size else 0.0
        m = max(1, math.ceil(T * fastest * 20.0 / (2.0 * math.pi)))
    else:
        dt_sim = _positive("dt_sim", dt_sim)
        m = int(round(T / dt_sim))
        if m < 1 or abs(m * dt_sim - T) > 1e-9 * T:
            raise StudyError(f"dt_sim = {dt_sim:g} s: must divide the sample period {T:g} s a whole number of times")
    h = T / m
    steps = periods * m
    if steps > MAX_TIME_STEPS:   # before, duration = 1e12 s asked numpy for petabytes (a MemoryError)
        raise StudyError(f"duration = {duration:g} s: {steps} fine steps of {h:g} s (allowed: at most "
                         f"{MAX_TIME_STEPS}; a shorter duration, or a longer dt_sim)")
    if not (noise_seed is None or isinstance(noise_seed, np.random.Generator)
            or (isinstance(noise_seed, (int, np.integer)) and not isinstance(noise_seed, bool) and noise_seed >= 0)):
        raise StudyError(f"noise_seed = {brief(noise_seed)}: expected an integer >= 0, a numpy Generator or None")

    # limits, units and noise
    actuator_limits = [_actuator_limit(a) for a in actuators] if actuators is not None else None
    if force_limit is not None:
        limits = _per_channel("force_limit", force_limit, nu)
        if np.any(~(limits > 0)):
            raise StudyError(f"force_limit = {force_limit!r}: must be positive (or inf)")
    elif actuators is not None:
        limits = np.array([limit for limit, _ in actuator_limits])
    else:
        limits = np.full(nu, math.inf)
    command_units = [unit for _, unit in actuator_limits] if actuators is not None else ["1"] * nu
    output_units = [_sensor_unit(s) for s in sensors] if sensors is not None else ["1"] * ny
    if noise_intensity is not None:
        intensity = _per_channel("noise_intensity", noise_intensity, ny)
        if np.any(intensity < 0):
            raise StudyError(f"noise_intensity = {noise_intensity!r}: must be >= 0")
    elif sensors is not None:
        intensity = np.array([s.noise for s in sensors], dtype=float)
    else:
        intensity = np.zeros(ny)
    rng = noise_seed if isinstance(noise_seed, np.random.Generator) else np.random.default_rng(noise_seed)
    noise = rng.standard_normal((periods, ny)) * np.sqrt(intensity / T) if np.any(intensity) \
        else np.zeros((periods, ny))

    # disturbance on the fine grid
    time = np.arange(steps + 1) * h
    if disturbance is None:
        dist = np.zeros((steps, nu))
    elif callable(disturbance):
        dist = np.array([np.broadcast_to(np.asarray(disturbance(t), dtype=float).ravel(), (nu,)) for t in time[:-1]])
    else:
        dist = np.asarray(disturbance, dtype=float)
        if dist.ndim == 1 and nu == 1:
            dist = dist[:, None]
        if dist.shape != (steps, nu):
            raise StudyError(f"disturbance: expected shape ({steps}, {nu}) (one row per fine step of {h:g} s), "
                             f"got {dist.shape}")

    Ad, Bd = _zoh(A, B, h)
    x = np.zeros(n) if x0 is None else np.asarray(x0, dtype=float).ravel().copy()
    if x.shape != (n,):
        raise StudyError(f"x0: expected {n} values, got {x.size}")
    xk = np.zeros(Ak.shape[0])
    outputs = np.empty((steps + 1, ny))
    measured = np.empty((steps + 1, ny))
    applied = np.empty((steps + 1, nu))
    requested = np.empty((steps + 1, nu))
    for k in range(periods):
        j0 = k * m
        y = C @ x + D @ dist[j0] if np.any(D) else C @ x
        ym = y + noise[k]
        u = -(Ck @ xk + Dk @ ym) + 0.0   # (+ 0.0: no negative zeros)
        xk = Ak @ xk + Bk @ ym
        ua = np.clip(u, -limits, limits)
        requested[j0:j0 + m], applied[j0:j0 + m], measured[j0:j0 + m] = u, ua, ym
        for j in range(j0, j0 + m):
            outputs[j] = C @ x + D @ (ua + dist[j])
            x = Ad @ x + Bd @ (ua + dist[j])
    # last point: the state at N T, under the last command
    outputs[steps] = C @ x + D @ (applied[steps - 1] + dist[steps - 1])
    requested[steps], applied[steps], measured[steps] = requested[steps - 1], applied[steps - 1], measured[steps - 1]
    dist_full = np.vstack([dist, dist[-1:]])

    sensor_names, actuator_names = list(P.output_labels), list(P.input_labels)

    def units(values):
        return values[0] if len(set(values)) == 1 else ", ".join(values)

    ds = xr.Dataset(
        {
            "outputs": (("time", "sensor"), outputs,
                        {"units": units(output_units), "long_name": "sensor outputs (without noise)"}),
            "measurements": (("time", "sensor"), measured,
                             {"units": units(output_units), "long_name": "sampled sensor outputs with noise, held"}),
            "commands": (("time", "actuator"), applied,
                         {"units": units(command_units), "long_name": "applied actuator commands (clipped), held"}),
            "requested": (("time", "actuator"), requested,
                          {"units": units(command_units), "long_name": "controller commands before clipping"}),
            "disturbance": (("time", "actuator"), dist_full,
                            {"units": units(command_units), "long_name": "input disturbance at the plant inputs"}),
        },
        coords={
            "time": ("time", time, {"units": "s", "long_name": "time"}),
            "sensor": ("sensor", sensor_names, {"long_name": "sensor output"}),
            "actuator": ("actuator", actuator_names, {"long_name": "actuator command"}),
            "sensor_units": ("sensor", output_units, {"long_name": "unit of each sensor output"}),
            "actuator_units": ("actuator", command_units, {"long_name": "unit of each actuator command"}),
        },
        attrs={
            "sample_period": T, "sample_rate": 1.0 / T, "dt_sim": h, "substeps": m,
            "limits": limits.tolist(), "noise_intensity": intensity.tolist(),
            "noise_seed": "" if noise_seed is None or isinstance(noise_seed, np.random.Generator) else str(noise_seed),
            "saturated": int(bool(np.any(applied != requested))), "sign": SIGN,
        },
    )
    return ds
