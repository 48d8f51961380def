"""What a report says about how far to trust a loop: the converged band and the limits of the linear model."""

from __future__ import annotations

import math

from ..closedloop.band import band_check
from ..closedloop.linear_limits import LEVEL_UNITS, limit_rows

__all__ = ["band_text", "plant_statement", "band_flags", "limits_table", "beyond_flags", "band_shading"]


def band_text(band):
    """One sentence: up to where the model's modes are converged."""
    if band is None:
        return ""
    return (f"The model's modes are converged up to {band.frequency_hz:.4g} Hz ({band.converged} of its {band.modes} "
            f"modes have a relative error estimate below {band.tolerance:g} against the model refined everywhere); "
            "above, its modes are the discretisation's, not the blade's (the true modes of that order lie lower "
            "and closer together), and figures shade that region.")


def band_shading(band, highest_hz):
    """The band the drawing shades on a figure whose modes reach ``highest_hz`` [Hz], and the caption's words.

    Returns ``(band_hz, text)``: ``(None, "")`` when the study has no band or
    every mode drawn lies within it; else the band [Hz] and
    ``"; grey: above the converged band ..."``.
    """
    if band is None or not band.frequency_hz < highest_hz:
        return None, ""
    return band.frequency_hz, (f"; grey: above the converged band at the operating point ({band.frequency_hz:.4g} Hz), "
                               "where the model's modes are not the blade's")


def plant_statement(band):
    """How a loop is judged: on the converged modes plus a stated model of the rest."""
    if band is None:
        return "The loop is judged on the full plant (every mode of the model)."
    return (f"The loop is judged on the full plant: the {band.converged} converged modes (up to {band.frequency_hz:.4g}"
            f" Hz) plus a stated model of the rest, the remaining {band.modes - band.converged} modes of the Ritz "
            "model, which keep the blade's static compliance at the transducers but whose frequencies are not the "
            "blade's; with the actuator and sensor dynamics. Verdicts that rest on the loop above the band are "
            "flagged.")


def band_flags(section, findings, P, K, band, name):
    """Check a loop against the band; each finding as a warning in ``section`` and a flag of ``name``."""
    if band is None:
        return {}
    check = band_check(P, K, band, name=name)
    for text in check["messages"]:
        if section is not None:
            section.text("Warning: " + text, "warning")
        if findings is not None:
            findings.flag(text, loop=name)
    return check


def _level(row):
    if not math.isfinite(row["level"]):
        return "never"
    return f"{row['level']:.3g} {LEVEL_UNITS[row['kind']]}"


def limits_table(section, findings, analysis, model, labels, name, rows=None):
    """Every response against the limits of the linear model: a table, the first limits reached, the flags.

    ``rows`` are :func:`sawblade.closedloop.linear_limits.limit_rows` of
    ``analysis`` where the caller has them already (else they are computed).
    """
    rows = limit_rows(analysis, model, labels) if rows is None else rows
    if not rows:
        section.text("No limits given (actuator gap, bias current, force_limit, current_limit, sensor range): the "
                     "responses are not checked against the range of the linear model.")
        return rows
    section.table(["loop", "disturbance", "output", "unit", "peak", "RMS", "limit", "value", "peak / limit",
                   "disturbance level at the limit", "beyond"],
                  [[r["loop"], r["case"], r["output"], r["unit"], r["peak"], r["rms"], r["limit"].what,
                    r["limit"].value, r["peak_ratio"], _level(r), "BEYOND" if r["beyond"] else ""] for r in rows],
                  caption="responses against the limits of the linear model (the loop is linear: a limit is "
                          "reached at the disturbance level limit / response per unit disturbance; for a white "
                          "disturbance the intensity W (limit / peak)^2)")
    for case in dict.fromkeys(r["case"] for r in rows if r["loop"] == "closed loop"):
        first = min((r for r in rows if r["loop"] == "closed loop" and r["case"] == case), key=lambda r: r["level"])
        section.text(f"Closed loop, {case}: the first limit reached is the {first['limit'].what} "
                     f"({first['limit'].value:.4g} {first['limit'].unit}, by the {first['output']}) at a disturbance "
                     f"of {_level(first)}.")
    for loop, case in dict.fromkeys((r["loop"], r["case"]) for r in rows if r["beyond"]):
        beyond = [r for r in rows if r["beyond"] and (r["loop"], r["case"]) == (loop, case)]
        text = f"{loop}, {case}: beyond the linear model: " + "; ".join(
            f"the {r['output']} peaks at {r['peak']:.3g} {r['unit']} (RMS {r['rms']:.3g}) against the "
            f"{r['limit'].what}, {r['limit'].value:.3g} {r['limit'].unit}" for r in beyond)
        section.text("Warning: " + text, "warning")
        if findings is not None:
            short = f"{loop}, {case}: " + "; ".join(f"{r['output']} {r['peak_ratio']:.3g} x the {r['limit'].what}"
                                                    for r in beyond)
            findings.flag(short, loop="open loop" if loop == "open loop" else name)
    return rows


def beyond_flags(rows, kind):
    """The responses to one disturbance case beyond a limit of the linear model, as the figures flag them.

    Parameters
    ----------
    rows : list of dict
        :func:`sawblade.closedloop.linear_limits.limit_rows`.
    kind : {'impulse', 'sinusoid', 'random'}
        The disturbance case.

    Returns
    -------
    dict
        ``'deflection'`` and ``'command'``: ``(short, sentence)`` pairs, one per
        response beyond its limit, the deflections' (unit m) and the others'
        (commands, forces, currents): a legend entry (``beyond: closed loop,
        3.5 x the limit``) and the caption's words (``closed loop: deflection
        at x = 0.3 m peaks at 3.5 x the gap g0 of actuator[0]``).
    """
    flags = {"deflection": [], "command": []}
    for r in rows:
        if r["kind"] == kind and r["beyond"]:
            flags["deflection" if r["unit"] == "m" else "command"].append(
                (f"beyond: {r['loop']}, {r['peak_ratio']:.3g} x the limit",
                 f"{r['loop']}: {r['output']} peaks at {r['peak_ratio']:.3g} x the {r['limit'].what}"))
    return flags
