"""The ``[ramp]`` section: a start-up through a speed ramp, open loop and with each named controller (held fixed,
a speed-scheduled one interpolated on the instantaneous speed)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..closedloop.linear_limits import actuator_limits, judge, point_limits
from ..closedloop.ramp import simulate_ramp
from ..errors import StudyError
from ..optional import write_netcdf
from ..study.controllers import file_stem
from ..units import position_label
from .grids import design_all
from .output import add_figure
from .stages import bar_title
from .trust import band_shading

__all__ = ["startup_section", "startup_rows"]


def _disturbances(study, spec):
    """The study's disturbance points with the force ``[ramp] disturbance`` asks for (their own kind without)."""
    return [d if spec.disturbance is None else dataclasses.replace(d, kind=spec.disturbance)
            for d in study.disturbances]


def _row(loop, output, unit, peak, rms, limits):
    """``[loop, output, unit, peak, RMS, limit, its value, peak / limit]`` judged against the tightest limit."""
    judged = judge(peak, rms, limits)
    shown = rms if math.isfinite(rms) else "not recorded"
    if judged is None:
        return [loop, output, unit, peak, shown, "none given", "", ""]
    tight, ratio, _, _ = judged
    return [loop, output, unit, peak, shown, tight.what, tight.value, ratio]


def startup_rows(model, name, result):
    """The table rows of one loop's ramp: deflection at each performance point and each actuator's demand.

    Parameters
    ----------
    model : ParametricSystem
        The model the ramp ran on (its actuators carry the limits).
    name : str
        The loop's name (``"open loop"`` or the controller's).
    result : RampResponse
        From :func:`sawblade.closedloop.ramp.simulate_ramp`.

    Returns
    -------
    list of list
        Peak and RMS over every time step against the tightest limit of the
        linear model (:mod:`sawblade.closedloop.linear_limits`): the gap of a
        magnet and the range of a position sensor at the point; the command
        of a force actuator, the coil current of a current-driven magnet (its
        command) against its bias current and ``current_limit``, and the
        actuator force against ``force_limit``.
    """
    rows = []
    for k, at in enumerate(result.performance_points):
        rows.append(_row(name, f"deflection at {position_label(at)}", "m", float(result.peak_deflection[k]),
                         float(result.rms_deflection[k]), point_limits(model, at)))
    if result.loop == "open":
        return rows
    for k, actuator in enumerate(model.actuators):
        limits = actuator_limits(actuator)
        unit = result.command_units[k]
        command = limits["coil current"] if actuator.model == "electromagnet" and unit == "A" else limits["command u"]
        rows.append(_row(name, f"command u[{k}] of {actuator.name}", unit, float(result.peak_command[k]),
                         float(result.rms_command[k]), command))
        if limits["actuator force"]:
            rows.append(_row(name, f"force of {actuator.name}", "N", float(result.peak_force[k]), math.nan,
                             limits["actuator force"]))
    return rows


def startup_section(report, study, controllers, out, files, findings=None, progress=None, band=None):
    """Simulate the study's ``[ramp]`` open loop and with its controllers; figure, table and data.

    Parameters
    ----------
    report : Report
    study : Study
        With a ``[ramp]`` table (:class:`~sawblade.study.spec.RampSpec`).
    controllers : dict
        ``{name: Design}`` already designed (:func:`sawblade.studies.grids.design_all`); the ramp's other
        controllers are designed here. A speed-scheduled one is interpolated on the instantaneous speed, the
        others held fixed (``u = -K y``).
    out : pathlib.Path
        ``startup_<loop>.nc`` (the histories) and ``startup.png`` go here.
    files : list
        Paths written are appended.
    findings : Findings, optional
        A loop whose ramp grows or whose peak passes a limit is flagged.
    band : ConvergedBand, optional
        The model's converged band at the operating point: the figure shades the frozen modes' frequencies
        above it.
    """
    from .. import plots

    spec = study.ramp
    ramp = spec.ramp()
    model = study.model()
    forces = _disturbances(study, spec)
    missing = [name for name in spec.controllers if name not in controllers]
    if missing:
        controllers = {**controllers, **design_all(study, missing)}
    scheduled = [name for name in spec.controllers if controllers[name].schedule is not None]
    loops = {"open loop": None, **{name: controllers[name].schedule if name in scheduled else
                                   controllers[name].controller for name in spec.controllers}}
    results = {}
    for name, K in loops.items():
        try:
            bar = bar_title(study, spec.title, name, progress=progress)
            results[name] = simulate_ramp(model, ramp, K, forces, modes=spec.modes, intensity=spec.intensity,
                                          amplitude=spec.amplitude, seed=spec.seed, progress=bar)
        except StudyError as error:
            raise StudyError(f"{study.source}: [ramp] ({name}): {error}") from None
    sec = report.section(spec.title)
    first = next(iter(results.values()))
    described = "; ".join(", ".join(f"{k} {v}" for k, v in d.items()) for d in first.disturbances)
    sec.text(f"The band run through the speed ramp {ramp.describe()} (MODEL.md section 7: the tension follows the "
             f"speed with eta = {study.operation.eta:g}, and the acceleration adds rho A c' G q), open loop and with "
             + (", ".join(spec.controllers) + (f" (u = -K y; {', '.join(scheduled)} interpolated on the "
                                               "instantaneous speed, any other held fixed)" if scheduled else
                                               " held fixed (u = -K y)") if spec.controllers else "no controller")
             + f"; forces: {described}. The blade keeps {first.modes} generalised coordinates (the transducers and "
             "the controller whole); exponential midpoint rule, exact at constant speed, with steps of at most "
             f"{min(r.step for r in results.values()):.3g} s (8 per period of the loop's highest frequency). "
             "Peaks and RMS values are taken over every step.")
    stems = []
    for name, result in results.items():
        stem = f"startup_{file_stem(name)}"
        write_netcdf(result.dataset(), out / f"{stem}.nc")
        files.append(out / f"{stem}.nc")
        stems.append(f"{stem}.nc")
    rows = []
    for name, result in results.items():
        rows += startup_rows(model, name, result)
    beyond = [row for row in rows if isinstance(row[7], float) and row[7] > 1.0]
    histories = [r.dataset() for r in results.values()]
    drawn = 4   # frozen modes drawn
    band_hz, shaded = band_shading(band, max(float(np.nanmax(ds["frozen_frequency"].isel(mode=slice(0, drawn))))
                                             for ds in histories) / (2 * math.pi))
    add_figure(sec, files, out / "startup.png",
               plots.ramp_response(histories, labels=list(results), modes=drawn, command=False, title=f"{spec.title}",
                                   flags=[f"beyond: {row[0]}, {row[7]:.3g} x the limit" for row in beyond],
                                   band_hz=band_hz),
               "From the top: the deflection at the sensor against time, open loop (grey, wide) and with each "
               "controller; the band speed; the frequencies of the lightly damped poles of the loop frozen at the "
               f"instantaneous speed (solid: open loop, dashed: controlled{shaded})."
               + (" Red '!': beyond the linear model over the ramp: "
                  + "; ".join(f"{row[0]}: {row[1]} peaks at {row[7]:.3g} x the {row[5]}" for row in beyond) + "."
                  if beyond else " Every peak within the limits of the linear model (table below)."))
    sec.table(["loop", "output", "unit", "peak", "RMS", "tightest limit (linear model)", "limit", "peak / limit"],
              rows, caption="peak and RMS over the ramp against the limits of the linear model")
    sec.table(["loop", "energy amplification", "stable through the ramp", "stable at the final speed"],
              [[name, float(r.amplification), "yes" if r.stable else "NO", "yes" if r.final_stable else "NO"]
               for name, r in results.items()],
              caption=f"largest growth of the blade energy over the record from any initial state (stable: at most "
                      f"{first.growth_limit:g})")
    sec.files(stems)
    if findings is not None:
        for name, result in results.items():
            if not result.stable:
                findings.flag(f"the start-up ({ramp.describe()}) {name}: the blade energy grows "
                              f"{result.amplification:.3g}-fold (unstable through the ramp)", loop=name)
        for row in beyond:
            findings.flag(f"the start-up ({ramp.describe()}) {row[0]}: {row[1]} peaks at {row[3]:.3g} {row[2]}, "
                          f"{row[7]:.3g} x its limit ({row[5]})", loop=row[0])
    return sec
