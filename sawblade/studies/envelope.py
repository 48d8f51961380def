"""The envelope-design section: a controller designed for a whole operating envelope beside the study's others."""

from __future__ import annotations

import math

from ..closedloop.envelope import envelope_grid, envelope_table
from .output import add_figure
from .stages import bar_title
from .summary import parameter_title

__all__ = ["envelope_section", "SCHEDULED_KIND", "COMPARISON_GRID"]

#: The kind of a speed-scheduled controller (branch ``sched``): its row in the comparison is kept apart.
SCHEDULED_KIND = "scheduled"

#: Values per axis of the grid on which every controller's worst case over the envelope is compared.
COMPARISON_GRID = 5

_UNITS = {"speed": "m/s", "tension": "N"}


def _range(study, key, low, high):
    """``speed 0 to 60 m/s``: an envelope axis in the study's words."""
    unit = _UNITS.get(key, study.parameter_units(key) if key.startswith("load.") else "")
    return f"{parameter_title(study, key)} {low:g} to {high:g} {unit}".rstrip()


def _lines_text(study, envelope, lines):
    """What the certificate covers: each axis on the lines through the other axes' grid values."""
    grid = envelope_grid(envelope, lines)
    parts = []
    for axis in envelope:
        others = [k for k in envelope if k != axis]
        where = " and ".join(f"{parameter_title(study, k)} = " + ", ".join(f"{v:g}" for v in grid[k])
                             + (f" {_UNITS[k]}" if k in _UNITS else "") for k in others)
        parts.append(f"{parameter_title(study, axis)} over its whole range" + (f" on the lines {where}" if where
                                                                               else ""))
    return "; ".join(parts)


def _certified_text(row):
    """``certified on all 6 lines`` or the lines that are not, with their stable sub-intervals."""
    lines = row["certified_stable_intervals"]

    def whole(line):
        low, high = row["envelope"][line["axis"]]
        tol = 1e-9 * max(high - low, 1.0)
        return len(line["stable"]) == 1 and abs(line["stable"][0][0] - low) <= tol and \
            abs(line["stable"][0][1] - high) <= tol

    bad = [line for line in lines if not whole(line)]
    if not bad:
        return f"yes, on all {len(lines)} lines"
    shown = []
    for line in bad[:3]:
        at = ", ".join(f"{k} = {v:g}" for k, v in line.items() if k not in ("axis", "stable", "undecided"))
        stable = ", ".join(f"{a:.4g} to {b:.4g}" for a, b in line["stable"]) or "nowhere"
        shown.append(f"{line['axis']} ({at}): stable {stable}")
    return f"no, {len(bad)} of {len(lines)} lines: " + "; ".join(shown) + ("; ..." if len(bad) > 3 else "")


def _count(number, noun):
    """``1 certificate round``, ``2 certificate rounds``."""
    return f"{number} {noun}" + ("" if number == 1 else "s")


def _others(point, envelope):
    """``eta = 1, xi = 0``: the operating parameters the envelope does not range over."""
    return ", ".join(f"{k} = {point[k]:g}" + (f" {_UNITS[k]}" if k in _UNITS else "")
                     for k in ("speed", "tension", "eta", "xi") if k in point and k not in envelope)


def _worst(value, point):
    if not math.isfinite(value):
        return ["unstable everywhere", ""]
    return [float(value), ", ".join(f"{k} = {v:g}" for k, v in point.items())]


def envelope_section(report, study, designs, out, files, findings=None, progress=None):
    """Each ``kind = "envelope"`` design beside the study's other controllers over its envelope.

    Parameters
    ----------
    report : Report
    study : Study
    designs : dict
        ``{name: Design}`` (:func:`sawblade.studies.grids.design_all`); the
        section is written for each design of kind ``"envelope"``.
    out : pathlib.Path
        ``envelope_<name>_history.png`` goes here.
    files : list
        Paths written are appended.
    findings : Findings, optional
        Each controller's certified verdict over the envelope.
    progress : bool, optional
        False: no progress bar (default: one over the controllers compared, on standard error).

    Notes
    -----
    Every fixed controller is evaluated on a ``COMPARISON_GRID``-per-axis grid of
    the envelope (certified peak gain and H2 norm from the disturbance forces to
    the deflections; the worst case over the points where its loop is stable)
    and certified on the envelope design's lines
    (:func:`sawblade.closedloop.envelope.envelope_table`). A design of kind
    :data:`SCHEDULED_KIND` gets its own row, left to its frozen-speed evaluation.
    """
    from .. import plots

    model = study.model()
    points = [d.at for d in study.disturbances] or None
    for name, design in designs.items():
        if design.kind != "envelope":
            continue
        settings = design.settings
        envelope = {k: (float(a), float(b)) for k, (a, b) in settings["envelope"].items()}
        lines = int(settings["grid"])
        summary = design.details["envelope_design"]
        objective = "peak gain [m/N]" if settings["objective"] == "peak_gain" else "H2 norm [m/(N s^0.5)]"
        words = " x ".join(_range(study, k, a, b) for k, (a, b) in envelope.items())
        fixed = {n: d.controller for n, d in designs.items() if d.kind != SCHEDULED_KIND}
        rows = envelope_table(model, fixed, envelope, count=COMPARISON_GRID, disturbances=points, certify=True,
                              lines=lines, progress=bar_title(study, "envelope designs", name, progress=progress))
        sec = report.section(f"Envelope design {name}: one controller for {words}")
        timings = summary["timings"]
        sec.text(f"{name} is a fixed state-space controller of order {design.order} (u = -K y) that minimises the "
                 f"worst closed-loop {settings['objective'].replace('_', ' ')} from the disturbance force to the "
                 f"deflection at the sensor over {words}, subject to stability there (BFGS on the max-function, "
                 f"from {settings['start'] or 'a random controller'} and {_count(settings['starts'], 'other start')}, "
                 f"{settings['iterations']} iterations each; MODEL.md section 7). It was designed on "
                 f"{timings['design_points']} points ({lines} per axis, then those the certificates added) in "
                 f"{timings['total']:.1f} s ({_count(timings['rounds'], 'certificate round')}). The other axes are at the "
                 f"study's values ({_others(settings['design_point'], envelope)}).")
        sec.text("What is certified (guardian map, stable for every value, not only at samples): "
                 + _lines_text(study, envelope, lines) + f"; {len(rows[0]['certified_stable_intervals'])} lines "
                 "for each controller. The open cells between the lines are not certified: there the comparison "
                 f"rests on a {COMPARISON_GRID} x {COMPARISON_GRID} grid of samples with certified norms.")
        table = []
        for row in rows:
            row["envelope"] = envelope
            kind = designs[row["name"]].kind
            table.append([row["name"], kind, row["order"], f"{row['stable_points']} of {row['points']}",
                          _certified_text(row)] + _worst(row["worst_peak_gain"], row["worst_peak_gain_point"] or {})
                         + [row["worst_h2"] if math.isfinite(row["worst_h2"]) else "unstable everywhere"])
            if findings is not None:
                verdict = "certified stable" if row["certified"] else "not certified stable"
                findings.note(row["name"], "stable", f"envelope {words}: {verdict} on the {lines}-per-axis lines")
                if math.isfinite(row["worst_peak_gain"]):
                    findings.note(row["name"], "peak", f"{row['worst_peak_gain']:.3g} m/N worst over the envelope "
                                                       f"{words} (stable samples)")
        for other, d in designs.items():
            if d.kind == SCHEDULED_KIND:  # evaluated frozen at each speed by its own code (branch sched)
                table.append([other, d.kind, d.order, "frozen-speed evaluation not implemented here", "-", "-", "-",
                              "-"])
        sec.table(["controller", "kind", "order", f"stable samples ({COMPARISON_GRID} x {COMPARISON_GRID})",
                   "certified stable on every line", "worst peak gain [m/N] (stable samples)", "where",
                   "worst H2 norm [m/(N s^0.5)] (stable samples)"], table,
                  caption=f"every controller over the envelope {words}; a design's worst case is over the samples "
                          "where its loop is stable (an unstable sample has no finite gain)")
        add_figure(sec, files, out / f"envelope_{name}_history.png",
                   plots.envelope_history(design.details["envelope_history"], ylabel=f"worst {objective}",
                                          title=f"{name}: worst case over the design points"),
                   "Convergence of the design: the worst case over the design points against the BFGS iteration, "
                   "for each start (the best continues), then after each round in which a certificate found a "
                   "crossing and added points.")
