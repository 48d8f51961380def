"""Study-level analyses: what a study file asks for, end to end.

These functions join the pieces (model, modes, sweeps, convergence, figures,
report) for the command line and for scripts; each returns plain data or
writes files, and none re-implements a computation found elsewhere.
"""

from __future__ import annotations

import math
import sys
import warnings
from pathlib import Path

import numpy as np

from .convergence import convergence, error_estimate
from .errors import SawbladeWarning
from .modes import STABILITY_NAMES
from .sweep import REDUCE_ABOVE, modes_dataset, sweep_points, sweep_reduced

__all__ = ["modes_summary", "sweep_study", "parse_range", "run_study", "run_campaign", "SHAPE_GRID"]

#: points along the span where mode shapes are compared when a sweep rebuilds the model
SHAPE_GRID = 241


def parse_range(text, name="--over", integer=False):
    """Parse ``START:STOP[:COUNT]`` into numbers.

    Raises
    ------
    StudyError
        With a one-line message naming the option.
    """
    from .errors import StudyError

    parts = text.split(":")
    try:
        numbers = [int(p) if integer else float(p) for p in parts]
    except ValueError:
        raise StudyError(f"{name} {text!r}: expected START:STOP{'' if integer else ':COUNT'} with numbers") from None
    if not all(math.isfinite(v) for v in numbers):
        raise StudyError(f"{name} {text!r}: values must be finite")
    return numbers


def speed_warnings(model, critical):
    """Warnings for an operating speed at or above the critical speed."""
    speed = model.parameters["speed"]
    if math.isfinite(critical) and speed >= critical:
        return [f"speed {speed:g} m/s is at or above the critical (divergence) speed {critical:.6g} m/s: "
                "the linear model is outside its range and predicts instability"]
    return []


def modes_summary(model, count=6, with_error_estimate=False):
    """Eigen-analysis at the model's operating point as a JSON-ready dict.

    Keys follow CONFIG.md: ``eigenvalues`` (``[re, im]`` pairs), ``frequencies_rad_s``,
    ``frequencies_hz``, ``damping_ratios``, ``critical_speed_m_s`` (null when
    infinite), plus ``growth_rates``, ``stability``, ``analytic_critical_speed_m_s``,
    ``warnings`` and, if asked, ``error_estimate``.
    """
    modes = model.modes(count)
    critical = model.critical_speed()
    analytic = model.analytic_critical_speed()
    notes = speed_warnings(model, critical)
    for text in notes:
        warnings.warn(text, SawbladeWarning, stacklevel=2)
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
    """Eigenvalues over any numeric parameter of a study, modes tracked.

    Affine parameters (speed, tension, eta, xi, load magnitudes) recombine the
    assembled matrices; any other dotted path (``blade.thickness``,
    ``load.0.at``, ``discretisation.terms``...) rebuilds the model at each
    value and tracks modes through their shapes on a fixed grid.

    Returns
    -------
    xarray.Dataset
        See :func:`sawblade.sweep.modes_dataset`.
    """
    model = study.model()
    count = min(int(count), model.size)
    if model.is_affine(parameter):
        if model.size > REDUCE_ABOVE:
            return sweep_reduced(model, parameter, values, count, progress=progress)
        return model.sweep(parameter, values, count=count, progress=progress)
    span = study.blade.span
    grid = np.linspace(0.0, span, SHAPE_GRID)

    def solve(value):
        m = study.replace(parameter, float(value)).model()
        if not np.isclose(m.blade.span, span):
            local = np.linspace(0.0, m.blade.span, SHAPE_GRID)
        else:
            local = grid
        modes = m.modes(min(m.size, count + max(4, count // 2)))
        return modes.eigenvalues, m.shape_functions(local) @ modes.vectors

    eigenvalues = sweep_points(solve, values, count, parameter, progress)
    units = study.parameter_units(parameter)
    return modes_dataset(parameter, values, eigenvalues, units, parameter)


def _figure(path, fig):
    from .plots import save

    save(fig, path)
    return path.name


def run_study(study, out_dir, progress=None, log=sys.stderr, scheduler=None, report=None):
    """Run every analysis a study lists and write data, figures and a report.

    Parameters
    ----------
    study : Study
        A loaded study (:func:`sawblade.load_study`).
    out_dir : path
        Folder for ``report.html``, NetCDF files and PNG figures (created).
    progress : bool, optional
        Progress bars on standard error.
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
    """
    from . import plots
    from .report import Report, software_versions

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    analysis = study.analysis
    files = []
    model = study.model()
    shared = report is not None
    if not shared:
        report = Report(f"sawblade study: {Path(study.source).name}")

    # -- model and modes ---------------------------------------------------
    summary, modes = modes_summary(model, analysis.modes, analysis.error_estimate)
    sec = report.section("Model and modes at the operating point")
    b, op = study.blade, study.operation
    sec.text(f"{b.model.capitalize()} of span {b.span:g} m, width {b.width:g} m, thickness {b.thickness:g} m; "
             + (f"{len(study.guides)} guides; " if study.guides else "")
             + f"tension {op.tension:g} N, speed {op.speed:g} m/s, eta = {op.eta:g}, xi = {op.xi:g}; "
             f"{summary['basis']} basis with {summary['terms']} terms; {len(study.loads)} loads, "
             f"{len(study.actuators)} actuators, {len(study.sensors)} sensors.")
    crit = summary["critical_speed_m_s"]
    analytic = summary["analytic_critical_speed_m_s"]
    sec.text("Critical (divergence) speed: " + ("none (stiffness independent of speed)" if crit is None else f"{crit:.6g} m/s")
             + ("" if analytic is None else f"; closed form {analytic:.6g} m/s"))
    for text in summary["warnings"]:
        sec.text("Warning: " + text, "warning")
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
        if study.is_plate:
            fig = plots.plate_mode_shapes(modes, b.span, b.width, analysis.mode_shapes)
            caption = "Complex plate modes: real and imaginary parts with nodal lines (black)."
        else:
            fig = plots.mode_shapes(modes, b.span, analysis.mode_shapes)
            caption = "Complex mode shapes: real and imaginary parts, 90 degrees apart in time."
        name = _figure(out / "mode_shapes.png", fig)
        files.append(out / name)
        sec.figure(name, caption)
        edge = 0.0 if study.is_plate else None
        name = _figure(out / "travelling_wave.png", plots.travelling_wave(modes, b.span, 0, edge_y=edge))
        files.append(out / name)
        sec.figure(name, "The first mode over one period: on a moving band the wave travels against the band.")

    # -- in-plane stress (plates) -------------------------------------------
    if study.is_plate:
        from .stress import plot_stress

        sec = report.section("In-plane stress")
        sec.text("Stress resultants N_x, N_xy, N_y [N/m] from the strain, the wheel and tensioning profiles "
                 "and the cutting and feed loads on the cutting edge (y = 0), at the operating point.")
        name = _figure(out / "stress.png", plot_stress(model.stress_field(), b.span, b.width))
        files.append(out / name)
        sec.figure(name, "In-plane stress field (tensile positive).")

    # -- sweeps ------------------------------------------------------------
    for k, spec in enumerate(analysis.sweeps):
        values = np.linspace(spec.start, spec.stop, spec.count)
        ds = sweep_study(study, spec.over, values, spec.modes or analysis.modes, progress)
        stem = f"sweep_{k}_{spec.over.replace('.', '_')}"
        ds.to_netcdf(out / f"{stem}.nc", engine="h5netcdf")
        files.append(out / f"{stem}.nc")
        sec = report.section(f"Campbell diagram over {spec.over}")
        name = _figure(out / f"{stem}.png", plots.campbell(ds, title=f"{spec.over} sweep"))
        files.append(out / name)
        sec.figure(name, "Frequencies and growth rates of the tracked modes; unstable ranges shaded.")
        unstable = (ds["instability"] > 0).any("mode").values
        if unstable.any():
            first = float(ds[spec.over].values[np.argmax(unstable)])
            sec.text(f"First unstable value: {spec.over} = {first:.6g}.")
        sec.text(f"Data: {stem}.nc")

    # -- convergence -------------------------------------------------------
    if analysis.converge is not None:
        spec = analysis.converge
        terms = np.unique(np.linspace(spec.terms[0], spec.terms[1], min(12, spec.terms[1] - spec.terms[0] + 1)).astype(int))
        ds = convergence(model, terms, tuple(spec.bases), spec.modes or analysis.modes)
        ds.to_netcdf(out / "convergence.nc", engine="h5netcdf")
        files.append(out / "convergence.nc")
        sec = report.section("Convergence in the number of terms")
        name = _figure(out / "convergence.png", plots.convergence_plot(ds))
        files.append(out / name)
        sec.figure(name, "Relative eigenvalue error against the number of terms for each basis.")
        rows = [[str(basis), int(n)] + [float(v) for v in ds["relative_error"].sel(basis=basis, terms=n).values]
                for basis in ds["basis"].values for n in ds["terms"].values]
        sec.table(["basis", "terms"] + [f"mode {m}" for m in ds["mode"].values], rows,
                  caption="relative eigenvalue error")

    # -- frequency response ------------------------------------------------
    spec = analysis.frequency_response
    if spec is not None and study.actuators and study.sensors:
        omega = 2 * np.pi * np.geomspace(spec.lowest_hz, spec.highest_hz, spec.points)
        H = model.frequency_response(omega, inputs=[spec.input], outputs=[spec.output])[:, 0, 0]
        sec = report.section("Frequency response")
        measured = overlays = None
        if spec.measured is not None:
            measured, overlays = _measured_overlay(sec, model, spec)
        name = _figure(out / "bode.png", plots.bode(omega, H, [f"sensor {spec.output} / actuator {spec.input}"],
                                                     overlays=overlays))
        files.append(out / name)
        sec.figure(name, "Frequency response from the actuator force to the sensor output"
                   + ("; dots: the measurement" + ("; dashed: the model with fitted damping" if spec.fit_modes else "")
                      if measured is not None else "") + ".")

    # -- control -------------------------------------------------------------
    if study.controller is not None and study.actuators and study.sensors:
        _control_section(report, study, out, files)

    # -- robustness ----------------------------------------------------------
    if study.robustness is not None:
        from .robustness import robustness_sections

        robustness_sections(report, study, out, files, scheduler=scheduler, progress=progress)

    # -- settings ------------------------------------------------------------
    sec = report.section("Settings and software")
    try:
        sec.preformatted(Path(study.source).read_text())
    except OSError:
        pass
    if shared:
        return {"report": None, "files": [str(f) for f in files]}
    sec.table(["software", "version"], software_versions())
    path = report.write(out / "report.html")
    return {"report": str(path), "files": [str(f) for f in files]}


def run_campaign(campaign, out_dir, progress=None, scheduler=None):
    """Run several studies into one report (the flagship study).

    Parameters
    ----------
    campaign : Campaign
        From :func:`sawblade.study.load_campaign`.
    out_dir : path
        The report goes to ``out_dir/report.html``; each study's data and
        figures to ``out_dir/<study file stem>/``.
    progress, scheduler
        As :func:`run_study`.

    Returns
    -------
    dict
        ``{"report": path, "files": [paths]}``.
    """
    from .report import Report, software_versions

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    report = Report(campaign.title)
    sec = report.section("Contents")
    sec.text(f"{len(campaign.studies)} studies from {Path(campaign.source).name}, each section titled by its "
             "study file; every study's data and figures are in the folder of its name.")
    sec.table(["study", "blade", "actuators", "sensors", "controllers"],
              [[Path(s.source).name, s.blade.model, len(s.actuators), len(s.sensors),
                ", ".join(c["name"] for c in s.controllers) or "none"] for s in campaign.studies])
    files = []
    for study in campaign.studies:
        stem = Path(study.source).stem
        report.prefix, report.folder = f"{stem}: ", stem
        files += run_study(study, out / stem, progress=progress, scheduler=scheduler, report=report)["files"]
    report.prefix, report.folder = "", ""
    sec = report.section("Settings and software")
    sec.preformatted(Path(campaign.source).read_text())
    sec.table(["software", "version"], software_versions())
    path = report.write(out / "report.html")
    return {"report": str(path), "files": files}


def _measured_overlay(sec, model, spec):
    """A measured response for the Bode plot and, with ``fit_modes``, a modal damping fit table."""
    from .validation import fit_modal_damping, read_frequency_response

    measured = read_frequency_response(spec.measured)
    overlays = [(measured.omega, measured.response, f"measured ({Path(spec.measured).name})", ".")]
    sec.text(f"Measured response: {Path(spec.measured).name}, {measured.omega.size} frequencies from "
             f"{measured.omega.min() / (2 * math.pi):.4g} to {measured.omega.max() / (2 * math.pi):.4g} Hz.")
    if spec.fit_modes:
        fit = fit_modal_damping(model, measured, modes=spec.fit_modes, input=spec.input, output=spec.output)
        overlays.append((measured.omega, fit.model_response, "model, fitted damping", "--"))
        sec.table(["mode", "stationary frequency [Hz]", "fitted damping ratio"],
                  [[k + 1, float(w / (2 * math.pi)), float(z)]
                   for k, (w, z) in enumerate(zip(fit.frequencies_rad_s, fit.damping_ratios))],
                  caption=f"modal damping fitted by least squares (rms relative misfit {fit.residual:.3g})")
    return measured, overlays


def _classical_margins(loop, omega):
    """Gain and phase margins of a SISO loop from its crossings, every crossing considered.

    Crossings are bracketed on the grid ``omega`` and bisected on the exact
    response. The phase margin is the smallest angle [deg] between ``L(j w_c)``
    and -1 over the gain crossovers ``|L| = 1`` (angles taken modulo 360
    degrees, so a loop whose phase has wound past -180 degrees several times
    is not reported with a spurious negative margin); the gain margin is the
    smallest factor ``1 / |L(j w_p)| > 1`` over the phase crossovers (``L``
    real and negative).
    """
    from .control.synthesis import _matrices
    from .robust import frequency_model

    model = frequency_model(*_matrices(loop))

    def L(w):
        return model.response(w)[:, 0, 0]

    def crossings(g, w, values):
        k = np.flatnonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0)
        lo, hi = w[k], w[k + 1]
        for _ in range(50):
            mid = np.sqrt(lo * hi) if np.all(lo > 0) else 0.5 * (lo + hi)
            left = np.sign(g(mid)) == np.sign(g(lo))
            lo, hi = np.where(left, mid, lo), np.where(left, hi, mid)
        return 0.5 * (lo + hi)

    Lw = L(omega)
    out = {}
    wc = crossings(lambda w: np.abs(L(w)) - 1.0, omega, np.abs(Lw) - 1.0)
    if wc.size:
        out["phase_margin_deg"] = float(np.min(180.0 - np.degrees(np.abs(np.angle(L(wc))))))
    else:
        out["phase_margin_deg"] = None
    wp = crossings(lambda w: L(w).imag, omega, Lw.imag)
    if wp.size:
        values = L(wp)
        factors = 1.0 / np.abs(values[values.real < 0])
        factors = factors[factors > 1.0]
        out["gain_margin"] = float(np.min(factors)) if factors.size else None
    else:
        out["gain_margin"] = None
    return out


def loop_margins(P, K):
    """Classical and disk margins of the loop ``L = K P`` broken at the plant input.

    Returns
    -------
    dict
        ``gain_margin`` [-] and ``phase_margin_deg`` [deg] (SISO loops, see
        :func:`_classical_margins`; None where the loop never crosses), and the
        balanced disk margin ``disk_margin`` with its
        ``disk_gain_margin`` [-] and ``disk_phase_margin_deg`` [deg] (any loop,
        :func:`_disk_margins`).
    """
    import control as ct

    loop = ct.series(P, K)  # K P: plant input to plant input
    poles = np.abs(np.concatenate([P.poles(), K.poles()]))
    poles = poles[poles > 0]
    low, high = (poles.min() / 10, poles.max() * 10) if poles.size else (1e-2, 1e5)
    omega = np.unique(np.concatenate([np.geomspace(low, high, 3000), poles]))
    out = dict.fromkeys(("gain_margin", "phase_margin_deg", "disk_margin", "disk_gain_margin",
                         "disk_phase_margin_deg"))
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if loop.ninputs == 1 and loop.noutputs == 1:
            out.update(_classical_margins(loop, omega))
        out.update(_disk_margins(loop))
    return out


def _disk_margins(loop):
    """Balanced (skew 0) disk margin of ``L`` in negative feedback, certified.

    ``alpha = 1 / ||S - I/2||_inf`` with ``S = (I + L)^-1`` (simultaneous
    perturbations at every loop channel for MIMO), the H-infinity norm by
    :func:`sawblade.robust.hinf_norm`; the loop tolerates gains in
    ``[(1 - alpha/2) / (1 + alpha/2), (1 + alpha/2) / (1 - alpha/2)]`` and
    phase changes up to ``2 atan(alpha / 2)``. (python-control's
    ``disk_margins`` samples a frequency grid and can miss the sharp
    resonances of a lightly damped loop: on the narrow rig it reported 1.87
    for a loop that goes unstable at a gain of 1.74.)
    """
    import control as ct

    from .robust import hinf_norm

    m = loop.ninputs
    S = ct.feedback(ct.ss(np.zeros((0, 0)), np.zeros((0, m)), np.zeros((m, 0)), np.eye(m)), loop)
    S = ct.ss(S.A, S.B, S.C, S.D - 0.5 * np.eye(m))
    norm, _ = hinf_norm(S)
    if not np.isfinite(norm) or norm <= 0:
        return {}
    alpha = 1.0 / norm
    gain = (1 + alpha / 2) / (1 - alpha / 2) if alpha < 2 else math.inf
    return {"disk_margin": float(alpha), "disk_gain_margin": float(gain),
            "disk_phase_margin_deg": float(np.degrees(2 * math.atan(alpha / 2)))}


def _control_section(report, study, out, files):
    """Design the study's controller; report it, its loop and its responses."""
    import control as ct

    from . import plots
    from .control.discrete import export_json
    from .control.synthesis import design
    from .responses import frequency_response, singular_values

    result = design(study)
    P, K = result.plant, result.controller
    sec = report.section(f"Control: {result.kind}")
    sec.text("Feedback convention: u = -K y. The loop is judged on the full plant.")
    rows = [("kind", result.kind), ("order", result.order), ("stable", str(result.stable)),
            ("stability margin b(P, K)", float(result.stability_margin))]
    if result.gamma is not None:
        rows.append(("gamma", float(result.gamma)))
    if getattr(result, "gamma_min", None) is not None:
        rows.append(("gamma_min", float(result.gamma_min)))
    margins = loop_margins(P, K)
    rows += [(name, value) for name, value in margins.items() if value is not None]
    sec.table(["quantity", "value"], rows)
    export_json(K, out / "controller.json", result.kind, result.settings)
    files.append(out / "controller.json")
    sec.text("Controller: controller.json (continuous time, u = -K y).")
    poles = np.asarray(result.closed_loop_poles)
    slow = poles[np.argsort(-poles.real)][:8]
    sec.table(["closed-loop pole", "real [1/s]", "imaginary [rad/s]", "damping ratio"],
              [[k + 1, float(z.real), float(z.imag), float(-z.real / abs(z)) if abs(z) > 0 else 0.0]
               for k, z in enumerate(slow)], caption="the eight least damped closed-loop poles")
    open_poles = P.poles()
    high = max(np.max(np.abs(open_poles)), 1.0)
    omega = np.geomspace(max(np.min(np.abs(open_poles[np.abs(open_poles) > 0])) / 3, 1.0), 3 * high, 800) \
        if np.any(np.abs(open_poles) > 0) else np.geomspace(1.0, 1e4, 800)
    # one Schur form per system for all frequencies; the loop P K is broken at the sensors
    P_jw, K_jw = frequency_response(P, omega), frequency_response(K, omega)
    loop_jw = np.einsum("nij,njk->nik", P_jw, K_jw)

    def response(H):
        if H.shape[1:] == (1, 1):
            return H[:, 0, 0]  # complex: gain and phase
        return singular_values(H)[:, 0]  # largest singular value

    curves = np.column_stack([response(P_jw), response(K_jw), response(loop_jw)])
    name = _figure(out / "control_bode.png", plots.bode(omega, curves, ["plant", "controller", "loop K P"],
                                                           title="plant, controller and loop"))
    files.append(out / name)
    sec.figure(name, "Frequency responses (largest singular value for several inputs or outputs).")
    closed = ct.feedback(P, K)
    t = np.linspace(0.0, 5.0 / max(-np.max(poles.real), 1e-3), 2000)
    t = t[t <= 2.0]
    open_response = ct.impulse_response(P, t)
    closed_response = ct.impulse_response(closed, t)
    y_open = np.atleast_2d(np.squeeze(open_response.outputs))[0] if P.ninputs == 1 else \
        np.asarray(open_response.outputs)[0, 0]
    y_closed = np.atleast_2d(np.squeeze(closed_response.outputs))[0] if P.ninputs == 1 else \
        np.asarray(closed_response.outputs)[0, 0]
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.2))
    ax.plot(t, y_open, lw=0.8, label="open loop")
    ax.plot(t, y_closed, lw=0.8, label="closed loop")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("sensor output")
    ax.set_title("impulse at actuator 0")
    ax.legend(fontsize="small")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    name = _figure(out / "control_impulse.png", fig)
    files.append(out / name)
    sec.figure(name, "Impulse response from actuator 0 to sensor 0, open and closed loop.")
    if result.stable:
        _closed_loop_responses(sec, study, result, out, files, (omega, P_jw, K_jw, loop_jw))
    else:
        sec.text("The closed loop is unstable: no disturbance, noise or effort responses.", "warning")


def _where(at):
    """A position [m] in words."""
    return f"({at[0]:g}, {at[1]:g}) m" if isinstance(at, tuple) else f"x = {at:g} m"


def _closed_loop_responses(sec, study, result, out, files, bode):
    """Disturbance, noise and effort responses, open loop against closed loop (:mod:`sawblade.responses`).

    ``bode`` is ``(omega, P, K, P K)``: frequencies [rad/s] and the responses
    of the plant, the controller and the loop already evaluated on them.
    """
    from . import plots
    from .responses import closed_loop_analysis, frequency_response, singular_values

    model = study.model()
    points = [d.at for d in study.disturbances] or [a.at for a in study.actuators]
    intensity = float(result.settings.get("process_noise") or 1.0)
    a = closed_loop_analysis(model, result.controller, points, intensity=intensity)
    maps, omega = a["maps"], a["omega"]
    z, d, u, noises = maps["deflections"], maps["disturbances"], maps["commands"], maps["noises"]
    at_z = [_where(s.at) for s in study.sensors]
    at_d = [_where(p) for p in points]
    units = maps["command_units"]
    pairs = [(j, i) for i in d for j in z][:4]

    # -- sinusoidal disturbances: frequency response and peak reduction
    labels = [f"w at {at_z[j]} / force at {at_d[i]}" for j, i in pairs]
    fig = plots.disturbance_response(omega, np.column_stack([a["open_response"][:, j, i] for j, i in pairs]),
                                     np.column_stack([a["closed_response"][:, j, i] for j, i in pairs]),
                                     labels, a["resonances"], title="deflection per unit disturbance force")
    name = _figure(out / "control_disturbance.png", fig)
    files.append(out / name)
    sec.text("Sinusoidal disturbances: the steady-state deflection amplitude per unit force amplitude is the "
             "frequency response from the disturbance force to the deflection at the sensor points, open loop "
             "(u = 0) and closed loop; the table compares the resonant peaks.")
    sec.figure(name, "Deflection per unit disturbance force [dB re 1 m/N]; dotted: open-loop resonances.")
    rows = []
    for j, i, peaks in a["peaks"][:4]:
        for k, f in enumerate(peaks["frequency"]):
            rows.append([f"{at_z[j]} / {at_d[i]}", k + 1, float(f / (2 * np.pi)), float(peaks["open_peak"][k]),
                         float(peaks["closed_peak"][k]), float(peaks["reduction_db"][k])])
    sec.table(["deflection / force", "resonance", "frequency [Hz]", "open-loop peak [m/N]",
               "closed-loop peak [m/N]", "peak reduction [dB]"], rows,
              caption="resonant peaks of the disturbance-to-deflection response (positive: lowered by the loop)")
    first = a["peaks"][0][2]
    if first["frequency"].size:
        sec.text(f"The loop changes the first resonant peak ({first['frequency'][0] / (2 * np.pi):.4g} Hz) of "
                 f"the deflection at {at_z[0]} per force at {at_d[0]} by {-first['reduction_db'][0]:+.3g} dB.")
    s = a["sinusoid"]
    f_hz = s["frequency"] / (2 * np.pi)
    so, sc = s["open"], s["closed"]
    j0 = int(z[0])
    fig = plots.time_histories([
        {"ylabel": "deflection [m]", "curves": [(so["time"], so["outputs"][:, j0], "open loop"),
                                                (sc["time"], sc["outputs"][:, j0], "closed loop")],
         "levels": [(so["amplitude"][j0], "open-loop steady amplitude"),
                    (sc["amplitude"][j0], "closed-loop steady amplitude")] if a["open_stable"] else []},
        {"ylabel": f"command u [{units[0]}]", "curves": [(sc["time"], sc["outputs"][:, int(u[0])], "closed loop")]},
    ], title=f"1 N sinusoidal force at {at_d[0]}, {f_hz:.4g} Hz")
    name = _figure(out / "control_sinusoid.png", fig)
    files.append(out / name)
    settle = [x["settling_time"][j0] for x in (sc, so)]
    sec.text(f"A 1 N sinusoidal force at {at_d[0]} at the first natural frequency ({f_hz:.4g} Hz), from rest: "
             f"the steady-state deflection amplitude at {at_z[0]} is {sc['amplitude'][j0]:.4g} m closed loop"
             + (f" (within 2 % after {settle[0]:.3g} s)" if np.isfinite(settle[0]) else "")
             + (f" and {so['amplitude'][j0]:.4g} m open loop" if a["open_stable"] else "; the open loop is unstable")
             + (f" (within 2 % after {settle[1]:.3g} s)." if np.isfinite(settle[1]) else "."))
    sec.figure(name, "Deflection and command under a sinusoidal disturbance force, from rest; dashed: the "
                     "steady-state amplitude |T(j omega)|.")

    # -- random disturbances
    r = a["random"]
    rc, ro = r["closed"], r["open"]
    if rc is not None:
        window = min(rc["duration"], 50 * 2 * np.pi / a["sinusoid"]["frequency"])
        keep = rc["time"] <= window
        curves = ([(ro["time"][keep], ro["outputs"][keep, j0], "open loop")] if ro is not None else []) \
            + [(rc["time"][keep], rc["outputs"][keep, j0], "closed loop")]
        levels = ([(ro["rms"][j0], "open-loop RMS")] if ro is not None else []) + [(rc["rms"][j0], "closed-loop RMS")]
        fig = plots.time_histories([
            {"ylabel": "deflection [m]", "curves": curves, "levels": levels},
            {"ylabel": f"command u [{units[0]}]", "curves": [(rc["time"][keep], rc["outputs"][keep, int(u[0])],
                                                              "closed loop")],
             "levels": [(rc["rms"][int(u[0])], "closed-loop RMS")]},
        ], title=f"white disturbance forces of intensity {intensity:g} N^2 s")
        name = _figure(out / "control_random.png", fig)
        files.append(out / name)
        sec.text(f"Random disturbances: independent white forces of intensity W = {intensity:g} N^2 s at each "
                 f"disturbance point (the controller's process_noise, else 1 N^2 s), simulated exactly at the "
                 f"samples (seed {rc['seed']}, {rc['duration']:.4g} s sampled every {rc['step']:.3g} s, started in "
                 "the stationary state). The RMS of each record is compared with the H2-norm prediction "
                 "RMS^2 = W ||T||_2^2 (the relative standard deviation of a simulated RMS is sqrt(tau_c / 2T), "
                 "tau_c the output's correlation time).")
        sec.figure(name, f"The first {window:.3g} s of the random records; dashed: RMS over the whole record.")
        names = [(int(j), f"deflection at {at_z[k]}", "m") for k, j in enumerate(z)] + \
            [(int(c), f"command u[{k}]", units[k]) for k, c in enumerate(u)]
        rows = []
        for index, label, unit in names:
            rows.append([label, unit] + ([float(ro["rms"][index]), float(ro["predicted_rms"][index]),
                                          float(ro["relative_std"][index])] if ro is not None else ["-"] * 3)
                        + [float(rc["rms"][index]), float(rc["predicted_rms"][index]),
                           float(rc["relative_std"][index])])
        sec.table(["output", "unit", "open-loop RMS", "predicted", "relative std", "closed-loop RMS",
                   "predicted", "relative std"], rows,
                  caption="RMS under white disturbance forces: simulated, predicted sqrt(W) ||T||_2, and the "
                          "expected relative scatter of the simulated value")

    # -- control effort
    imp = a["impulse"]["closed"]
    sec.table(["disturbance", "actuator", "quantity", "unit", "peak", "RMS"],
              [list(row) for row in a["effort"]],
              caption=f"closed-loop control effort for disturbances at {at_d[0]} (impulse: RMS over "
                      f"{imp['time'][-1]:.3g} s; sinusoid: steady state; random: the record)")

    # -- sensor noise
    K = result.controller
    noise = a["noise"]
    H = a["closed_response"]
    to_u = singular_values(H[:, u][:, :, noises])[:, 0]
    to_z = singular_values(H[:, z][:, :, noises])[:, 0]
    K_response = frequency_response(K, omega)
    fig = plots.noise_sensitivity(omega, to_u, to_z, controller=singular_values(K_response)[:, 0],
                                  labels=[result.kind], title="closed loop from sensor noise")
    name = _figure(out / "control_noise.png", fig)
    files.append(out / name)
    sec.text("Sensor noise: the closed-loop gain from the noise added to the sensor outputs to the commands "
             "(K S, equal to |K| where the loop gain is small) and to the deflections (the complementary "
             "sensitivity seen at the blade); with the sensors' noise intensities the H2 norms predict the RMS "
             "the noise causes.")
    sec.figure(name, "Noise to command and noise to deflection (largest singular value); dotted: |K|.")
    rows = []
    for k in range(len(noises)):
        V = float(noise["intensity"][k])
        for label, norms, rms, unit in (("command", noise["h2_command"], noise["rms_command"], units),
                                        ("deflection", noise["h2_deflection"], noise["rms_deflection"], None)):
            for j in range(norms.shape[0]):
                target = f"{label} u[{j}] [{unit[j]}]" if unit else f"deflection at {at_z[j]} [m]"
                rows.append([f"sensor {k}", target, V, float(norms[j, k]),
                             float(np.sqrt(V) * norms[j, k]) if V > 0 else 0.0])
    sec.table(["noise", "to", "intensity [output^2 s]", "H2 norm", "predicted RMS"], rows,
              caption="closed-loop H2 norms from sensor noise (inf: a controller feedthrough passes white noise)")

    # -- singular values
    fig = plots.singular_value_plot(bode[0], [singular_values(H) for H in bode[1:]],
                                    ["plant P", "controller K", "loop P K"], title="singular values")
    name = _figure(out / "control_sigma.png", fig)
    files.append(out / name)
    sec.figure(name, "Largest (solid) and smallest (dashed) singular values of the plant, the controller and the "
                     "loop broken at the sensors (one input and output: the gain).")
