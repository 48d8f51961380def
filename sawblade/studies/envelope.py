"""The envelope-design section: a controller designed for a whole operating envelope beside the study's others."""

from __future__ import annotations

import math

from ..closedloop.envelope import envelope_grid, envelope_table
from ..closedloop.responses import command_unit
from .output import add_figure
from .stages import bar_title
from .summary import parameter_range, parameter_title, study_name, unit_suffix

__all__ = ["envelope_section", "SCHEDULED_KIND", "COMPARISON_GRID"]

#: The kind of a speed-scheduled controller (branch ``sched``): its row in the comparison is kept apart.
SCHEDULED_KIND = "scheduled"

#: Values per axis of the grid on which every controller's worst case over the envelope is compared.
COMPARISON_GRID = 5

def _lines_text(study, envelope, lines):
    """What the certificate covers: each axis on the lines through the other axes' grid values."""
    grid = envelope_grid(envelope, lines)
    parts = []
    for axis in envelope:
        others = [k for k in envelope if k != axis]
        where = " and ".join(f"{parameter_title(study, k)} = " + ", ".join(f"{v:g}" for v in grid[k])
                             + unit_suffix(study, k) for k in others)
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


def _others(study, point, envelope):
    """``eta = 1, cutting load (load[0]) = 10000 N/m``: the operating parameters and loads the envelope does not
    range over, in the study's words."""
    return ", ".join(f"{parameter_title(study, k)} = {v:g}{unit_suffix(study, k)}" for k, v in point.items()
                     if k not in envelope and (k in ("speed", "tension", "eta", "xi") or k.startswith("load.")))


def _worst(value, point):
    """The worst value and where (``speed = 0, load.0.value = 11000``: the parameters' names and SI values, as
    ``--over`` takes them)."""
    if not math.isfinite(value):
        return ["unstable everywhere", ""]
    return [float(value), ", ".join(f"{k} = {v:g}" for k, v in point.items())]


def _structure_text(design):
    """``a fixed state-space controller of order 4``, ``rate feedback with a second-order roll-off``."""
    structure = design.settings.get("structure", "statespace")
    if structure == "rate":
        return ("collocated rate feedback with a second-order roll-off (its gain, roll-off frequency and damping "
                f"designed; order {design.order})")
    if structure == "static":
        return "a static output-feedback gain"
    return f"a fixed state-space controller of order {design.order}"


def _is_range_design(design):
    """An envelope design over ranges (``peak_gain`` or ``h2``), not a cutting-load one (it has no such section:
    its certified limit is in the control and limit sections; here it is one more fixed controller)."""
    return design.kind == "envelope" and "envelope_design" in design.details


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
    from .. import plots_robust

    model = study.model()
    points = [d.at for d in study.disturbances] or None
    for name, design in designs.items():
        if not _is_range_design(design):
            continue
        settings = design.settings
        envelope = {k: (float(a), float(b)) for k, (a, b) in settings["envelope"].items()}
        lines = int(settings["grid"])
        summary = design.details["envelope_design"]
        unit = "m/N" if settings["objective"] == "peak_gain" else "m/(N s^0.5)"
        objective = ("peak gain" if settings["objective"] == "peak_gain" else "H2 norm") + f" [{unit}]"
        words = " x ".join(parameter_range(study, k, a, b) for k, (a, b) in envelope.items())
        fixed = {n: d.controller for n, d in designs.items() if d.kind != SCHEDULED_KIND}
        rows = envelope_table(model, fixed, envelope, count=COMPARISON_GRID, disturbances=points, certify=True,
                              lines=lines, progress=bar_title(study, "envelope designs", name, progress=progress))
        grid_words = " x ".join([str(COMPARISON_GRID)] * len(envelope))
        sec = report.section(f"Envelope design {name}: one controller for {words}")
        timings = summary["timings"]
        sec.text(f"{name} is {_structure_text(design)} (u = -K y) that minimises the "
                 f"worst closed-loop {settings['objective'].replace('_', ' ')} from the disturbance force to the "
                 f"deflection at the sensor over {words}, subject to stability there (BFGS on the max-function, "
                 f"from {settings['start'] or 'a random controller'} and {_count(settings['starts'], 'other start')}, "
                 f"{settings['iterations']} iterations each; MODEL.md section 7). It was designed on "
                 f"{timings['design_points']} points ({lines} per axis, then those the certificates added) in "
                 f"{timings['total']:.1f} s ({_count(timings['rounds'], 'certificate round')}). The other axes are at the "
                 f"study's values ({_others(study, settings['design_point'], envelope)}).")
        units = sorted({command_unit(a)[0] for a in model.actuators})
        demand_unit = f"{'/'.join(units)}/N"
        if settings.get("demand") is not None:
            sec.text(f"Actuator demand: the peak gain from the disturbance force to every actuator command is held "
                     f"at or below demand = {settings['demand']:g} {demand_unit} at every design point (a barrier "
                     f"in the optimisation; a start above it is first brought below it); {name} reaches "
                     f"{summary['worst_demand']:.4g} {demand_unit} there.")
        sec.text("What is certified (guardian map, stable for every value, not only at samples): "
                 + _lines_text(study, envelope, lines) + f"; {len(rows[0]['certified_stable_intervals'])} lines "
                 "for each controller. The open cells between the lines are not certified: there the comparison "
                 f"rests on a {grid_words} grid of samples with certified norms.")
        table = []
        for row in rows:
            row["envelope"] = envelope
            d = designs[row["name"]]
            kind = d.kind + (f" ({d.settings['objective']})" if d.kind == "envelope" else "")
            table.append([row["name"], kind, row["order"], f"{row['stable_points']} of {row['points']}",
                          _certified_text(row)]
                         + _worst(row["worst_peak_gain"], row["worst_peak_gain_point"] or {})
                         + _worst(row["worst_h2"], row["worst_h2_point"] or {})
                         + [row["worst_demand"] if math.isfinite(row["worst_demand"]) else "unstable everywhere"])
            if findings is not None:
                verdict = "certified stable" if row["certified"] else "not certified stable"
                findings.note(row["name"], "stable", f"envelope {words}: {verdict} on the {lines}-per-axis lines "
                                                     "(between them: at the samples only)")
                if math.isfinite(row["worst_peak_gain"]):
                    findings.note(row["name"], "peak", f"{row['worst_peak_gain']:.3g} m/N worst over the envelope "
                                                       f"{words} (stable samples)")
        for other, d in designs.items():
            if d.kind == SCHEDULED_KIND:  # evaluated frozen at each speed by its own code (branch sched)
                table.append([other, d.kind, d.order, "frozen-speed evaluation not implemented here", "-", "-", "-",
                              "-", "-", "-"])
        sec.table(["controller", "kind", "order", f"stable samples ({grid_words})",
                   "certified stable on every line", "worst peak gain [m/N] (stable samples)", "where",
                   "worst H2 norm [m/(N s^0.5)] (stable samples)", "where",
                   f"worst command peak gain [{demand_unit}] (stable samples)"], table,

                  caption=f"every controller over the envelope {words}; a design's worst case is over the samples "
                          "where its loop is stable (an unstable sample has no finite gain)")
        add_figure(sec, files, out / f"envelope_{name}_history.png",
                   plots_robust.envelope_history(design.details["envelope_history"], ylabel=f"worst {objective}",
                                          title=f"{study_name(study)}: {name}, order {design.order}, for {words}\n"
                                                "worst case over the design points",
                                          final=(design.details["worst_value"],
                                                 f"{name}: {design.details['worst_value']:.3g} {unit} over its "
                                                 f"{timings['design_points']} design points")),
                   "Convergence of the design: the worst case over the design points against the BFGS iteration, "
                   "for each start (colour, dashes and markers; the best continues), then after each round in which "
                   "a certificate found a crossing and added points; dotted: the design's worst case over its "
                   f"{timings['design_points']} design points, as the table states it"
                   + ("; red x on the top edge: an iteration at which a design point's loop was unstable (no "
                      "finite value)" if any(v is None for *_, v in design.details["envelope_history"]) else "")
                   + ".")
