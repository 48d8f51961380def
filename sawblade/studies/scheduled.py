"""The report section of a speed-scheduled controller: beside the study's fixed designs, frozen and along ramps."""

from __future__ import annotations

import math

__all__ = ["scheduled_section"]

#: Frozen speeds sampled over the schedule's range in the comparison (ends included).
FROZEN_SPEEDS = 31
#: Seconds of the start-up and run-down ramps over the schedule's range.
RAMP_SECONDS = 2.0


def _certificate_text(certificate):
    if "undecided" in certificate:
        return f"undecided ({certificate['undecided']})"
    intervals = certificate.get("stable_intervals", [])
    low, high = certificate["interval"]
    if certificate.get("stable"):
        return f"stable for every frozen speed in [{low:g}, {high:g}] m/s"
    parts = ", ".join(f"[{a:.6g}, {b:.6g}]" for a, b in intervals) or "nowhere"
    return f"stable only on {parts} m/s of [{low:g}, {high:g}]"


def _number(value, unit=""):
    return f"{value:.4g}{unit}" if math.isfinite(value) else "unstable"


def scheduled_section(report, study, designs, findings=None):
    """Each ``kind = "scheduled"`` design beside the study's other controllers (issue: speed scheduling).

    Parameters
    ----------
    report : Report
    study : Study
    designs : dict
        ``{name: Design}``; the section is written for each design of kind ``"scheduled"``.
    findings : Findings, optional
        Each scheduled controller's certified frozen-speed verdict and worst peak gain.

    Notes
    -----
    The frozen-speed certificate comes from the design
    (:func:`sawblade.closedloop.scheduled.certify_schedule`, piece by piece
    between the grid speeds). The comparison
    (:func:`sawblade.closedloop.scheduled.compare_controllers`) samples
    :data:`FROZEN_SPEEDS` frozen speeds over the schedule's range (certified
    peak gain from the disturbance forces to the deflections; the worst case)
    and simulates a start-up and a run-down over that range in
    :data:`RAMP_SECONDS` s each, the scheduled controller interpolated on the
    instantaneous speed and the others held fixed.
    """
    from ..closedloop.ramp import SpeedRamp
    from ..closedloop.scheduled import compare_controllers

    for name, design in designs.items():
        if design.kind != "scheduled":
            continue
        speeds = design.details["schedule"]["at"]
        low, high = float(speeds[0]), float(speeds[-1])
        controllers = {name: design.schedule}
        controllers.update({n: d.controller for n, d in designs.items() if d.kind != "scheduled"})
        ramps = {"start-up": SpeedRamp(low, high, RAMP_SECONDS), "run-down": SpeedRamp(high, low, RAMP_SECONDS)}
        rows = compare_controllers(study, controllers, speeds=(low, high), count=FROZEN_SPEEDS, ramps=ramps)
        sec = report.section(f"Speed-scheduled controller {name}: designs at {len(speeds)} speeds, interpolated")
        sec.text(f"{name} interpolates the state-feedback and observer gains of {design.details['schedule']['design']} "
                 f"designs made at {', '.join(f'{c:g}' for c in speeds)} m/s, in one realisation of the design plant, "
                 "linearly on the measured speed (held beyond the ends; MODEL.md section 7). Frozen at each speed, "
                 f"the certificate (guardian map, piece by piece between the grid speeds) says: "
                 f"{_certificate_text(design.details['certified'])}. Beside it every other controller of the study, "
                 f"held fixed: the worst peak gain over {FROZEN_SPEEDS} frozen speeds in [{low:g}, {high:g}] m/s, and "
                 f"the peak and RMS deflection along a start-up and a run-down over that range in {RAMP_SECONDS:g} s "
                 "each under the study's disturbances.")
        table = []
        for row in rows:
            table.append([row["name"], "scheduled" if row["scheduled"] else designs[row["name"]].kind, row["order"],
                          f"{row['stable_speeds']} of {row['speeds']}", _number(row["worst_peak_gain"]),
                          row["worst_speed"] if math.isfinite(row["worst_peak_gain"]) else "-"]
                         + [x for label in ramps for x in
                            (_number(row[f"{label}_peak_deflection"]) if row[f"{label}_stable"] else "unstable",
                             _number(row[f"{label}_rms_deflection"]) if row[f"{label}_stable"] else "unstable")])
        sec.table(["controller", "kind", "order", "stable frozen speeds", "worst peak gain [m/N]", "at [m/s]"]
                  + [f"{label} {what} deflection [m]" for label in ramps for what in ("peak", "RMS")], table,
                  caption="frozen: the worst over the sampled speeds where the loop is stable; ramps: the largest "
                          "over the deflection outputs")
        if findings is not None:
            findings.note(name, "stable", f"speed {low:g}-{high:g} m/s frozen: "
                                          f"{_certificate_text(design.details['certified'])} (certified)")
            for row in rows:
                if not row["scheduled"]:    # before, the summary said nothing of where a fixed one is stable
                    findings.note(row["name"], "stable", f"speed {low:g}-{high:g} m/s frozen: stable at "
                                                         f"{row['stable_speeds']} of {row['speeds']} samples")
                if math.isfinite(row["worst_peak_gain"]):
                    over = (f"{row['speeds']}" if row["stable_speeds"] == row["speeds"] else
                            f"the {row['stable_speeds']} stable of {row['speeds']}")
                    findings.note(row["name"], "peak", f"{row['worst_peak_gain']:.3g} m/N worst over {over} "
                                                       f"frozen speeds in [{low:g}, {high:g}] m/s")
