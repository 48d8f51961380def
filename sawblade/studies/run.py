"""Study-level analyses: what a study file asks for, end to end.

These functions join the pieces (model, modes, sweeps, convergence, figures,
report) for the command line and for scripts; each returns plain data or
writes files, and none re-implements a computation found elsewhere.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

from ..bounds import brief, check_flag
from ..progress import check_progress
from ..convergence import ROUNDING_ERROR, convergence, error_estimate, refined_discretisation
from ..errors import SawbladeWarning, StudyError, warn
from ..files import path_text
from ..modes import STABILITY_NAMES, mode_count, unresolved_damping
from ..optional import write_netcdf
from ..study.controllers import check_mode_counts
from ..study.tables import check_study
from ..sweep import eigenvalues_of, modes_dataset, reduces, sweep_points, sweep_reduced
from ..units import unit_label
from .control import control_section, measured_overlay
from .output import add_figure, mark_unfinished, output_lock, run_footer
from .stages import Stages
from .summary import Findings, fill_summary, operating_words, parameter_range, parameter_title, study_name
from .trust import band_shading, band_text

__all__ = ["modes_summary", "sweep_study", "check_sweep_terms", "parse_range", "run_study", "check_mode_counts",
           "SHAPE_GRID"]


def parse_range(text, name="--over", integer=False):
    """Parse ``START:STOP[:COUNT]`` into numbers.

    Raises
    ------
    StudyError
        With a one-line message naming the option.
    """
    integer = check_flag("integer", integer)
    parts = text.split(":")
    try:
        numbers = [int(p) if integer else float(p) for p in parts]
    except ValueError:
        raise StudyError(f"{name} {brief(text)}: expected START:STOP{'' if integer else ':COUNT'} with numbers") \
            from None
    if not all(math.isfinite(v) for v in numbers):
        raise StudyError(f"{name} {brief(text)}: values must be finite")
    return numbers


def speed_warnings(model, critical):
    """Warnings for an operating speed at or above the critical speed."""
    speed = model.parameters["speed"]
    if math.isfinite(critical) and speed >= critical:
        return [f"speed {speed:g} m/s is at or above the critical (divergence) speed {critical:.6g} m/s: "
                "the linear model is outside its range and predicts instability"]
    return []


def _end_text(end):
    """``"clamped at x = 0 m"``, with an elastic end's springs."""
    where = "both ends" if end.at == "both" else f"x = {end.at:g} m"
    springs = f" (k_T = {end.k_T:g} N/m, k_R = {end.k_R:g} N m/rad)" if end.model == "elastic" else ""
    return f"{end.model} at {where}{springs}"


def modes_summary(model, count=6, with_error_estimate=False):
    """Eigen-analysis at the model's operating point as a JSON-ready dict.

    Keys follow CONFIG.md: ``eigenvalues`` (``[re, im]`` pairs), ``frequencies_rad_s``,
    ``frequencies_hz``, ``damping_ratios``, ``critical_speed_m_s`` (null when
    infinite), plus ``growth_rates``, ``stability``, ``analytic_critical_speed_m_s``,
    ``warnings`` and, if asked, ``error_estimate``. ``count`` beyond the model's modes gives them all (the
    command line's ``--modes`` goes up to :data:`~sawblade.bounds.MAX_MODES` whatever the model).
    """
    with_error_estimate = check_flag("with_error_estimate", with_error_estimate)
    count = mode_count(count, model.size, clip=True)   # --modes: up to MAX_MODES, whatever the model
    modes = model.modes(count)
    critical = model.critical_speed()
    analytic = model.analytic_critical_speed()
    notes = speed_warnings(model, critical)
    unresolved = modes.unresolved_damping()
    if unresolved:
        notes.append(unresolved)
    for text in notes:
        warn(text, SawbladeWarning, stacklevel=2)
    lam = modes.eigenvalues
    out = {
        "eigenvalues": [[float(z.real), float(z.imag)] for z in lam],
        "frequencies_rad_s": modes.frequencies_rad_s.tolist(),
        "frequencies_hz": modes.frequencies_hz.tolist(),
        "damping_ratios": modes.damping_ratios.tolist(),
        "growth_rates": modes.growth_rates.tolist(),
        "stability": [STABILITY_NAMES[int(k)] for k in modes.stability],
        "critical_speed_m_s": _finite(critical),
        "analytic_critical_speed_m_s": None if analytic is None else _finite(analytic),
        "basis": model.discretisation.basis,
        "terms": model.discretisation.terms,
        "warnings": notes,
    }
    if with_error_estimate:
        out["error_estimate"] = error_estimate(model, count, modes=modes).tolist()
    return out, modes


def _finite(value):
    return float(value) if math.isfinite(value) else None


def sweep_study(study, parameter, values, count=6, progress=None):
    """Eigenvalues over any numeric parameter of a study, modes tracked (``count`` of them, all the model's where
    it has fewer, as ``--modes`` allows).

    Affine parameters (speed, tension, eta, xi, load magnitudes) recombine the
    assembled matrices; any other dotted path (``blade.thickness``,
    ``load.0.at``, ``discretisation.terms``...) rebuilds the model at each
    value and tracks modes through their shapes on a fixed grid.

    Returns
    -------
    xarray.Dataset
        See :func:`sawblade.sweep.modes_dataset`.
    """
    from ..study.parameters import check_acting

    check_acting(study, parameter, "modes", where=f"sweep over {parameter}")
    model = study.model()
    count = mode_count(count, model.size, clip=True)   # --modes: up to MAX_MODES, whatever the model
    check_sweep_terms(study, parameter, values, count)
    if model.is_affine(parameter):
        if reduces(model.size, np.size(values)):
            return sweep_reduced(model, parameter, values, count, progress=progress)
        return model.sweep(parameter, values, count=count, progress=progress)

    whole = study.canonical(parameter) == "discretisation.terms"

    def solve(value):
        # the tracking also solves between two points where a step is ambiguous: a number of terms there is whole
        # (before, 7.5 terms between 6 and 9 was refused with a message naming a value no one gave)
        m = study.replace(parameter, round(value) if whole else float(value)).model()
        modes = m.modes(min(m.size, count + max(4, count // 2)))
        return modes.eigenvalues, m.shape_functions(_shape_points(m.blade)) @ modes.vectors, modes.rounding_scale

    eigenvalues, rounding = sweep_points(solve, values, count, parameter, progress, with_rounding=True)
    units = unit_label(study.parameter_units(parameter))   # as the affine route labels it
    return modes_dataset(parameter, values, eigenvalues, units, parameter, rounding)


def check_sweep_terms(study, parameter, values, count, where=None):
    """Refuse a sweep over ``discretisation.terms`` whose fewest terms make a model the study file cannot make,
    or one with fewer than the ``count`` modes it tracks (before, the tracking failed on the missing columns
    with an ``IndexError``); other parameters pass.

    Parameters
    ----------
    study : Study
    parameter : str
        The swept parameter.
    values : sequence of float
        Its values (numbers of terms, whole).
    count : int
        The modes the sweep tracks.
    where : str, optional
        The sweep in messages (``"analysis.sweep[0] (start = 2, stop = 30)"``; default the sweep's range).

    Raises
    ------
    StudyError
        One line naming the sweep, the fewest terms, the modes of their model and the modes tracked.
    """
    if study.canonical(parameter) != "discretisation.terms":
        return
    fewest = int(min(values))
    where = where or f"sweep over discretisation.terms = {fewest}:{int(max(values))}"
    try:
        size = study.model(terms=fewest).size
    except StudyError as error:
        reason = str(error).removeprefix(f"{study.source}: ")
        raise StudyError(f"{study.source}: {where}: {reason}") from None
    if size < count:
        raise StudyError(f"{study.source}: {where}: the model of {fewest} terms has {size} modes, fewer than the "
                         f"{count} the sweep tracks (allowed: at most {size} modes, or a sweep from at least "
                         f"{count} terms)")


def _shape_points(blade):
    """Where mode shapes are compared along a sweep that rebuilds the model: at the same relative positions
    (``SHAPE_GRID`` along a beam; a grid of ``(x, y)`` on a plate)."""
    x = np.linspace(0.0, blade.span, SHAPE_GRID)
    if blade.model != "plate":
        return x
    gx, gy = np.meshgrid(x[::4], np.linspace(0.0, blade.width, 5), indexing="ij")
    return np.column_stack([gx.ravel(), gy.ravel()])


def run_study(study, out_dir, progress=None, log=None, scheduler=None, report=None):
    """Run every analysis a study lists and write data, figures and a report.

    Parameters
    ----------
    study : Study
        A loaded study (:func:`sawblade.load_study`).
    out_dir : path
        Folder for ``report.html``, NetCDF files and PNG figures (created): a
        non-empty str or os.PathLike.
    progress : bool, optional
        Progress bars on standard error.
    log : file, optional
        Where the stage headers go (``[2/3] study: title``); default the
        standard error at the time of the call.
    scheduler : str or distributed.Client, optional
        dask.distributed scheduler for the ``[robustness]`` grids (default: this
        process). Their points are saved in ``out_dir`` as they finish, so an
        interrupted run resumes where it stopped.
    report : Report, optional
        Add the sections to this report (see :func:`run_campaign`) instead of
        writing ``out_dir/report.html``.

    Returns
    -------
    dict
        ``{"report": path, "files": [paths]}`` (``report`` is None when the
        sections went into a given report).

    Raises
    ------
    StudyError
        When another run is writing into ``out_dir`` (it holds
        ``out_dir/.sawblade.lock``, released when that run ends, however it ends),
        or ``out_dir`` cannot be made a folder (a file is there or above it).
    """
    check_progress(progress)
    check_mode_counts(check_study(study))
    path_text("out_dir =", out_dir, "folder")   # an int failed in pathlib; "" wrote into the current folder
    # models the file cannot make (too few terms for its element ends) are refused before the folder is touched
    model = study.model()
    size = model.size
    if _needs_band(study):   # the model refined for its error estimate: too many terms refused here, not mid-run
        try:
            refined_discretisation(model)
        except StudyError as error:
            raise StudyError(f"{study.source}: {error}") from None
    for sweep in study.analysis.sweeps:   # the fewest terms a sweep over them asks for, likewise
        check_sweep_terms(study, sweep.over, (sweep.start, sweep.stop),
                          min(sweep.modes or study.analysis.modes, size),
                          f"{sweep.name} (start = {sweep.start:g}, stop = {sweep.stop:g})")
    out = Path(out_dir)
    with output_lock(out):
        if report is None:
            mark_unfinished(out, study.source)
        return _run_study(study, out, progress, scheduler, report, sys.stderr if log is None else log)


def _running_tension(blade, op):
    """``" (running tension R0 + eta rho A c^2 = 307.5 N)"`` where the speed raises it (MODEL.md section 1), else ``""``."""
    rise = op.eta * blade.mass_per_length * op.speed ** 2
    return f" (running tension R0 + eta rho A c^2 = {op.tension + rise:.6g} N)" if rise > 0.0 else ""


def _needs_band(study):
    """Whether a run draws or judges anything the converged band bears on."""
    a = study.analysis
    return bool(a.error_estimate or study.robustness is not None or study.ramp is not None or (
        study.actuators and study.sensors and (a.frequency_response is not None or study.controller is not None)))


def _titled(study, path):
    """``cutting load (load[0]) [N/m]``: a parameter in the study's words, with its SI unit."""
    unit = study.parameter_units(path)
    return parameter_title(study, path) + (f" [{unit_label(unit)}]" if unit and unit != "1" else "")


def _run_study(study, out, progress, scheduler, report, log=None):
    from .. import plots
    from ..convergence import estimated_band
    from ..report import Report, software_versions

    started = time.perf_counter()
    analysis = study.analysis
    files = []
    model = study.model()
    shared = report is not None
    if not shared:
        report = Report(f"sawblade study: {Path(study.source).name}")
    stages = Stages(study, log)
    findings = Findings(lambda path: _titled(study, path))
    overview = report.section("Summary")

    # -- model and modes ---------------------------------------------------
    stages.next()
    summary, modes = modes_summary(model, analysis.modes, analysis.error_estimate)
    band = estimated_band(model, analysis.band_tolerance) if _needs_band(study) else None
    sec = report.section("Model and modes at the operating point")
    b, op = study.blade, study.operation
    sec.text(f"{b.model.capitalize()} of span {b.span:g} m, width {b.width:g} m, thickness {b.thickness:g} m; "
             + (f"{len(study.guides)} guides; " if study.guides else "")
             + "".join(f"{_end_text(end)}; " for end in study.ends)
             + f"tension (the static strain force R0) {op.tension:g} N, speed {op.speed:g} m/s, eta = {op.eta:g}, "
             f"xi = {op.xi:g}{_running_tension(b, op)}; "
             f"{summary['basis']} basis with {summary['terms']} terms; {len(study.loads)} loads, "
             f"{len(study.actuators)} actuators, {len(study.sensors)} sensors.")
    crit = summary["critical_speed_m_s"]
    analytic = summary["analytic_critical_speed_m_s"]
    sec.text("Critical (divergence) speed: " + ("none (stiffness independent of speed)" if crit is None else f"{crit:.6g} m/s")
             + ("" if analytic is None else f"; closed form {analytic:.6g} m/s"))
    if any(np.atleast_1d(study.damping.modal)):
        sec.text("Modal damping: its matrix is built once, on the stationary modes (speed 0) at the operating "
                 "point's tension, loads and stresses, and kept wherever a sweep, grid, limit or certificate below "
                 "varies one of those: the damping ratios hold exactly at the operating point only.")
    for text in summary["warnings"]:
        sec.text("Warning: " + text, "warning")
        findings.flag(text)
    if band is not None:
        sec.text(band_text(band))
        findings.remark(f"The model's modes are converged up to {band.frequency_hz:.4g} Hz ({band.converged} of "
                        f"{band.modes}, relative error estimate below {band.tolerance:g}); figures shade above.")
    else:
        text = ("The modes are not checked for convergence in the number of terms (analysis.error_estimate = "
                "false): no converged band is known, and the figures shade none.")
        sec.text(text)
        findings.remark(text)
    header = ["mode", "frequency [Hz]", "frequency [rad/s]", "growth rate [1/s]", "damping ratio", "stability"]
    if "error_estimate" in summary:
        header.append("relative error estimate")
    rows = []
    for k in range(len(modes)):
        row = [k + 1, summary["frequencies_hz"][k], summary["frequencies_rad_s"][k], summary["growth_rates"][k],
               summary["damping_ratios"][k], summary["stability"][k]]
        if "error_estimate" in summary:
            row.append(summary["error_estimate"][k])
        rows.append(row)
    sec.table(header, rows)
    if analysis.mode_shapes:
        drawn = min(analysis.mode_shapes, len(modes))
        band_hz, shaded = band_shading(band, float(np.max(modes.frequencies_hz[:drawn])))
        operating = operating_words(study)
        if study.is_plate:
            fig = plots.plate_mode_shapes(modes, b.span, b.width, drawn, title=f"{study_name(study)}: the lowest {drawn} modes\nat {operating}", band_hz=band_hz)
            caption = ("Complex plate modes, each divided by its peak value (colour: w / max|w|, -1 blue to 1 red): "
                       f"real and imaginary parts with nodal lines (black){shaded.replace('grey', 'titled grey')}.")
        else:
            fig = plots.mode_shapes(modes, b.span, drawn, title=f"{study_name(study)}: the lowest {drawn} modes\nat "
                                    f"{operating}", band_hz=band_hz)
            caption = ("Complex mode shapes, each divided by its peak value: real and imaginary parts, 90 degrees "
                       f"apart in time{shaded}.")
        add_figure(sec, files, out / "mode_shapes.png", fig, caption)
        edge = 0.0 if study.is_plate else None
        add_figure(sec, files, out / "travelling_wave.png",
                   plots.travelling_wave(modes, b.span, 0, edge_y=edge, title=f"{study_name(study)} at {operating}"),
                   "The first mode over one period" + ("" if edge is None else " along the cutting edge (y = 0)")
                   + ": on a moving band the wave travels against the band.")

    # -- in-plane stress (plates) -------------------------------------------
    if study.is_plate:
        from ..plots_stress import plot_stress

        stages.next()
        sec = report.section("In-plane stress")
        sec.text("Stress resultants N_x, N_xy, N_y [N/m] from the strain, the wheel and tensioning profiles "
                 "and the cutting and feed loads on the cutting edge (y = 0), at the operating point.")
        add_figure(sec, files, out / "stress.png", plot_stress(model.stress_field(), b.span, b.width),
                   "In-plane stress field (tensile positive).")

    # -- sweeps ------------------------------------------------------------
    for k, spec in enumerate(analysis.sweeps):
        stages.next()
        values = np.linspace(spec.start, spec.stop, spec.count)
        title = parameter_title(study, spec.over)
        bars = f"{study_name(study)}: Campbell diagram over the {title}" if progress is None else progress
        ds = sweep_study(study, spec.over, values, spec.modes or analysis.modes, bars)
        stem = f"sweep_{k}_{spec.over.replace('.', '_')}"
        write_netcdf(ds, out / f"{stem}.nc")
        files.append(out / f"{stem}.nc")
        sec = report.section(f"Campbell diagram over the {title}")
        band_hz, shaded = band_shading(band, float(ds["frequency_hz"].max()))
        axis = ds.attrs["parameter"]     # the abscissa in the study's words, as its title (load 0: the cutting load)
        drawn = ds.assign_coords({axis: ds[axis].assign_attrs(long_name=title)})
        add_figure(sec, files, out / f"{stem}.png",
                   plots.campbell(drawn, title=f"{study_name(study)}: "
                                            f"{parameter_range(study, spec.over, spec.start, spec.stop)}\nat "
                                            + operating_words(study, skip={spec.over.removeprefix('operation.')}),
                                  band_hz=band_hz),
                   "Frequencies and growth rates of the tracked modes (each its colour, dashes and marker); unstable "
                   "ranges shaded red" + (f"; growth rates on a symmetric log axis (linear within "
                                          f"{plots.GROWTH_LINTHRESH:g} 1/s of zero), a slow flutter visible beside "
                                          "fast decay" if
                                          bool((ds["instability"] > 0).any()) else "") + f"{shaded}.")
        unresolved = unresolved_damping(eigenvalues_of(ds), ds["rounding_band"].values)
        if unresolved:
            sec.text(f"Rounding: {unresolved}.")
            warn(f"{title} sweep: {unresolved}", SawbladeWarning, stacklevel=2)
        unstable = (ds["instability"] > 0).any("mode").values
        if unstable.any():
            first = float(ds[spec.over].values[np.argmax(unstable)])
            sec.text(f"First unstable value: {title} ({spec.over}) = {first:.6g} {study.parameter_units(spec.over)}.")
            findings.note("open loop", "limit", f"first unstable {title} in the sweep: {first:.6g} "
                                                f"{study.parameter_units(spec.over)}")
        sec.files([f"{stem}.nc"])

    # -- convergence -------------------------------------------------------
    if analysis.converge is not None:
        spec = analysis.converge
        terms = np.unique(np.linspace(spec.terms[0], spec.terms[1], min(12, spec.terms[1] - spec.terms[0] + 1)).astype(int))
        stages.next()
        ds = convergence(model, terms, tuple(spec.bases), spec.modes or analysis.modes)
        write_netcdf(ds, out / "convergence.nc")
        files.append(out / "convergence.nc")
        sec = report.section("Convergence in the number of terms")
        against = f"the {ds.attrs['reference_basis']} basis with {ds.attrs['reference_terms']} terms"
        add_figure(sec, files, out / "convergence.png",
                   plots.convergence_plot(ds, title=f"{study_name(study)}: against {against}, at "
                                                    f"{operating_words(study)}", tolerance=analysis.band_tolerance,
                                          rounding=ROUNDING_ERROR),
                   f"Relative eigenvalue error of each mode (colour and marker) against the number of terms for each "
                   f"basis (line style), against {against}; dotted: the band tolerance "
                   f"({analysis.band_tolerance:g}), below which a mode counts as converged; grey: below "
                   f"{ROUNDING_ERROR:.2g}, the eigen-solver's rounding"
                   + (f"; open markers: an error of 0 or below {plots.ERROR_FLOOR:g}, drawn at {plots.ERROR_FLOOR:g}"
                      if bool((ds["relative_error"] < plots.ERROR_FLOOR).any()) else "") + ".")
        rows = [[str(basis), int(n)] + [float(v) for v in ds["relative_error"].sel(basis=basis, terms=n).values]
                for basis in ds["basis"].values for n in ds["terms"].values]
        sec.table(["basis", "terms"] + [f"mode {m}" for m in ds["mode"].values], rows,
                  caption="relative eigenvalue error")
        sec.files(["convergence.nc"])

    # -- frequency response ------------------------------------------------
    spec = analysis.frequency_response
    if spec is not None and study.actuators and study.sensors:
        stages.next()
        omega = 2 * np.pi * np.geomspace(spec.lowest_hz, spec.highest_hz, spec.points)
        H = model.frequency_response(omega, inputs=[spec.input], outputs=[spec.output])[:, 0, 0]
        sec = report.section("Frequency response")
        measured = overlays = None
        if spec.measured is not None:
            measured, overlays = measured_overlay(sec, model, spec)
        band_hz = None if band is None else band.frequency_hz
        add_figure(sec, files, out / "bode.png", plots.bode(omega, H, [f"sensor {spec.output} / actuator {spec.input}"],
                                                     overlays=overlays, band_hz=band_hz),
                   "Frequency response from the actuator force to the sensor output"
                   + ("; dots: the measurement" + ("; dashed: the model with fitted damping" if spec.fit_modes else "")
                      if measured is not None else "")
                   + ("" if band_hz is None or band_hz >= spec.highest_hz else
                      f"; shaded: above the converged band ({band_hz:.4g} Hz)") + ".")

    # -- control -------------------------------------------------------------
    if study.controller is not None and study.actuators and study.sensors:
        stages.next()
        control_section(report, study, out, files, band=band, findings=findings, progress=progress)

    # -- robustness ----------------------------------------------------------
    designs = {}
    if study.robustness is not None:
        from ..studies.sections import robustness_sections

        designs = robustness_sections(report, study, out, files, scheduler=scheduler, progress=progress, band=band,
                                      findings=findings, stages=stages)

    # -- placement -----------------------------------------------------------
    if "placement" in study.data:
        from .placement import placement_section

        stages.next()
        placement_section(report, study, out, files, findings, progress=progress, log=log)

    # -- start-up ------------------------------------------------------------
    if study.ramp is not None:
        from .startup import startup_section

        stages.next()
        startup_section(report, study, designs, out, files, findings, progress=progress, band=band)

    # -- settings ------------------------------------------------------------
    stages.next()
    fill_summary(overview, findings)
    sec = report.section("Settings and software")
    try:
        sec.preformatted(Path(study.source).read_text())
    except OSError:
        pass
    if shared:
        return {"report": None, "files": [str(f) for f in files]}
    sec.table(["software", "version"], software_versions())
    report.footer = run_footer(started)
    path = report.write(out / "report.html")
    return {"report": str(path), "files": [str(f) for f in files]}


#: points along the span where mode shapes are compared when a sweep rebuilds the model
SHAPE_GRID = 241
