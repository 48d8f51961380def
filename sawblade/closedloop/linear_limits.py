"""Responses against the limits of the linear model: gaps, bias currents, saturation, sensor ranges.

The loop is linear, so every response scales with its disturbance: the level at
which a limit is reached is the limit over the response per unit disturbance
(squared for a white disturbance's intensity, whose responses scale with its
square root). :func:`limit_rows` judges the responses of
:func:`sawblade.closedloop.responses.closed_loop_analysis` this way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Limit", "point_limits", "actuator_limits", "largest_level", "judge", "limit_rows", "LEVEL_UNITS"]

#: Unit of each disturbance case's level: impulse, sinusoid amplitude, white intensity.
LEVEL_UNITS = {"impulse": "N s", "sinusoid": "N", "random": "N^2 s"}


@dataclass(frozen=True)
class Limit:
    """One bound of the linear model on the magnitude of an output.

    Attributes
    ----------
    what : str
        What it is, e.g. ``"gap g0 of actuator[0]"``.
    value : float
        The bound (SI, > 0; ``inf``: none).
    unit : str
    """

    what: str
    value: float
    unit: str


def _same_point(a, b):
    return np.allclose(np.atleast_1d(a), np.atleast_1d(b), rtol=0.0, atol=1e-12)


def point_limits(model, point):
    """Limits on the deflection [m] at ``point``: the gaps of the magnets and the ranges of position sensors there."""
    found = [Limit(f"gap g0 of {a.name}", float(a.gap), "m") for a in model.actuators
             if a.model == "electromagnet" and _same_point(a.at, point)]
    found += [Limit(f"range of {s.name}", float(s.range), "m") for s in model.sensors
              if s.measures == "position" and _same_point(s.at, point) and math.isfinite(getattr(s, "range", math.inf))]
    return found


def actuator_limits(actuator):
    """Limits on an actuator's ``"command u"``, ``"actuator force"`` and ``"coil current"`` (dict of lists).

    A magnet's coil current is bounded by its bias current (the linear model of the
    pair biased at ``i0 +- i`` holds for ``|i| <= i0``) and by ``current_limit``;
    the force by ``force_limit`` (the command itself, for a force actuator).
    """
    name = actuator.name
    force = [Limit(f"force_limit of {name}", float(actuator.force_limit), "N")] \
        if math.isfinite(actuator.force_limit) else []
    out = {"command u": force if actuator.model == "force" else [], "actuator force": [] if actuator.model == "force"
           else force, "coil current": []}
    if actuator.model == "electromagnet":
        out["coil current"].append(Limit(f"bias current i0 of {name} (linear range)", float(actuator.bias_current), "A"))
        if math.isfinite(actuator.current_limit):
            out["coil current"].append(Limit(f"current_limit of {name}", float(actuator.current_limit), "A"))
    return out


def largest_level(peak, limit, level=1.0, exponent=1):
    """The disturbance level at which a response of ``peak`` at ``level`` reaches ``limit``.

    ``level (limit / peak) ** exponent``: exponent 1 for an impulse or a sinusoid's amplitude,
    2 for a white disturbance's intensity. ``inf`` for a zero peak.
    """
    peak = abs(float(peak))
    if peak == 0.0:
        return math.inf
    return float(level) * (float(limit) / peak) ** exponent


def judge(peak, rms, limits, level=1.0, exponent=1):
    """The tightest of ``limits`` for a response: ``(limit, peak / limit, RMS / limit, largest level)``.

    Returns None without a finite limit. The tightest is the one reached at
    the lowest disturbance level (the smallest limit).
    """
    finite = [x for x in limits if math.isfinite(x.value)]
    if not finite:
        return None
    tight = min(finite, key=lambda x: x.value)
    return tight, abs(peak) / tight.value, abs(rms) / tight.value, largest_level(peak, tight.value, level, exponent)


def _cases(analysis, loop):
    """``(case, kind, peak, rms, level, exponent)`` of a loop's responses (None where absent)."""
    imp, sin, rnd = analysis["impulse"][loop], analysis["sinusoid"][loop], analysis["random"][loop]
    f = analysis["sinusoid"]["frequency"] / (2 * math.pi)
    cases = [("impulse 1 N s", "impulse", imp["peak"], imp["rms"], 1.0, 1),
             (f"sinusoid 1 N at {f:.4g} Hz", "sinusoid", sin["amplitude"], sin["amplitude"] / math.sqrt(2), 1.0, 1)]
    if rnd is not None:
        W = analysis["random"]["intensity"]
        cases.append((f"random {W:g} N^2 s", "random", rnd["peak"], rnd["rms"], W, 2))
    return cases


def _outputs(analysis, model, labels):
    """``(label, index, unit, scale, limits)`` of every output with a limit; coil currents are forces / k_i."""
    maps = analysis["maps"]
    out = []
    for k, j in enumerate(maps["deflections"]):
        out.append((f"deflection at {labels[k]}", int(j), "m", 1.0, point_limits(model, _point(analysis, model, k))))
    for k, actuator in enumerate(model.actuators):
        limits = actuator_limits(actuator)
        c, f, k_i = int(maps["commands"][k]), int(maps["forces"][k]), maps["current_gains"][k]
        out.append((f"command u[{k}]", c, maps["command_units"][k], 1.0, limits["command u"]))
        force = f"control force k_i i of {actuator.name}" if k_i else f"force of {actuator.name}"
        out.append((force, f, "N", 1.0, limits["actuator force"]))
        if k_i:
            out.append((f"coil current of {actuator.name}", f, "A", 1.0 / k_i, limits["coil current"]))
    return [o for o in out if any(math.isfinite(x.value) for x in o[4])]


def _point(analysis, model, k):
    """The ``k``-th performance point of an analysis (its ``points``, else the model's sensor points)."""
    points = analysis.get("points")
    return points[k] if points is not None else model.sensors[k].at


def limit_rows(analysis, model, labels):
    """Every response of a loop against the limits of the outputs it drives.

    Parameters
    ----------
    analysis : dict
        From :func:`sawblade.closedloop.responses.closed_loop_analysis`.
    model : ParametricSystem
        Its model (actuators and sensors carry the limits).
    labels : sequence of str
        Names of the performance points, in order.

    Returns
    -------
    list of dict
        One per loop (open, where stable, and closed), disturbance case and
        output with a limit: ``loop``, ``case``, ``kind`` (``impulse``,
        ``sinusoid``, ``random``), ``output``, ``unit``, ``peak``, ``rms``,
        ``limit`` (:class:`Limit`), ``peak_ratio``, ``rms_ratio``, ``level``
        (the disturbance level at which the limit is reached, in
        ``LEVEL_UNITS[kind]``) and ``beyond`` (the peak exceeds the limit).
    """
    rows = []
    loops = (["open"] if analysis["open_stable"] else []) + ["closed"]
    outputs = _outputs(analysis, model, labels)
    for loop in loops:
        for case, kind, peak, rms, level, exponent in _cases(analysis, loop):
            for label, index, unit, scale, limits in outputs:
                if loop == "open" and unit != "m":
                    continue  # no command without the loop
                p, r = float(peak[index]) * scale, float(rms[index]) * scale
                tight, ratio, rms_ratio, largest = judge(p, r, limits, level, exponent)
                rows.append({"loop": f"{loop} loop", "case": case, "kind": kind, "output": label, "unit": unit,
                             "peak": p, "rms": r, "limit": tight, "peak_ratio": ratio, "rms_ratio": rms_ratio,
                             "level": largest, "beyond": ratio > 1.0})
    return rows
