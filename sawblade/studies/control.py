"""The control section of a study's report: the design, its margins, and closed-loop responses."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..lti.cache import poles as poles_of
from ..robust.margins import format_gain_ranges, loop_margins
from ..transducers import actuator_parameters
from ..units import position_label
from .output import save_figure
from .stages import bar_title
from .summary import controller_name
from .trust import band_flags, band_text, beyond_flags, limits_table, plant_statement

__all__ = ["control_section", "measured_overlay"]


def measured_overlay(sec, model, spec):
    """A measured response for the Bode plot and, with ``fit_modes``, a modal damping fit table."""
    from ..validation import fit_modal_damping, read_frequency_response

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


def _shaped_margin_text(study, result):
    """Which plant each margin of a loop-shaping design is of, and why b(P, K) may be far below 1/gamma."""
    count = result.settings.get("modes")
    design = f"the {count} lowest stationary modes" if count else "the full model"
    return ("b(P, K) is the margin of the full plant P, from the actuator commands to the sensor outputs in their "
            "units, with K = W1 K_inf W2: it changes with the units (the scale) of u and y, as the gain, phase and "
            "disk margins do not. The design's own margin is b(W2 Pd W1, K_inf) of the shaped design plant "
            f"(Pd: {design}), at least 1/gamma = {1 / float(result.gamma):.3g}. The weights make the two differ: "
            "a b(P, K) far below 1/gamma does not by itself mean a fragile loop, nor a large one a robust loop.")


def control_section(report, study, out, files, band=None, findings=None, progress=None):
    """Design the study's controller; report it, its loop and its responses.

    ``band`` (:func:`sawblade.convergence.estimated_band`) shades the figures
    above the converged band and checks the loop against it; ``findings``
    (:class:`sawblade.studies.summary.Findings`) collects what the summary states;
    progress bars on stderr name the study and the steps unless ``progress`` is False.
    """
    import control as ct

    from .. import plots
    from ..control.discrete import export_json
    from ..studies.designs import design
    from ..closedloop.responses import frequency_response, impulse_response, singular_values
    from ..progress import progress_bar

    name = controller_name(study.controller)
    label = bar_title(study, "control", name, progress=progress)
    bar = progress_bar(label, "control", total=5, unit="step")
    result = design(study)
    bar.update(1)
    P, K = result.plant, result.controller
    band_hz = None if band is None else band.frequency_hz
    sec = report.section(f"Control: {name}" + ("" if name == result.kind else f" ({result.kind})"))
    sec.text("Feedback convention: u = -K y. " + plant_statement(band) + " " + band_text(band))
    band_flags(sec, findings, P, K, band, name)
    bar.update(1)
    if findings is not None:
        findings.note(name, "margin", f"{float(result.stability_margin):.3g} at the design point")
    rows = [("kind", result.kind), ("order", result.order), ("stable", str(result.stable)),
            ("stability margin b(P, K) (P: commands to sensor outputs, in their units)",
             float(result.stability_margin))]
    if result.gamma is not None:
        rows.append(("gamma", float(result.gamma)))
    if getattr(result, "gamma_min", None) is not None:
        rows.append(("gamma_min", float(result.gamma_min)))
    shaped = result.details.get("shaped_margin")
    if shaped is not None:
        rows.append(("b(W2 Pd W1, K_inf) of the shaped design plant", shaped))
    margins = loop_margins(P, K)
    bar.update(1)
    ranges = margins.pop("stabilising_gain_range")
    note = margins.pop("margins_note", None)
    margins.pop("stable")
    rows += [(name, value) for name, value in margins.items() if value is not None]
    if ranges is not None:
        rows.append(("gain factors k > 0 with u = -k K y stable", format_gain_ranges(ranges)))
    reduced = result.details.get("reduction_result")
    if reduced:
        rows += [("reduced from order", reduced["full_order"]), ("reduction", reduced["method"]),
                 ("||K - K_r||_inf", reduced["error"])]
        if reduced["error_bound"] is not None:
            rows.append(("bound 2 sum of discarded Hankel singular values", reduced["error_bound"]))
        rows.append(("b(P, K) change by the reduction", reduced["margin_change"]))
    sec.table(["quantity", "value"], rows)
    if shaped is not None and result.gamma is not None:
        sec.text(_shaped_margin_text(study, result))
    if note:
        sec.text(f"Margins: {note}.", "warning")
    for k, actuator in enumerate(study.actuators):
        sec.table(["quantity", "value"], [("position", position_label(actuator.at))] + actuator_parameters(actuator),
                  caption=f"actuator[{k}]: the model the controller was designed for")
        if actuator.model == "electromagnet" and actuator.drive == "voltage":
            sec.text("Voltage drive: L di/dt + R i + k_e w_t = v with k_e = k_i (energy conservation); L and R "
                     "are those of the circuit the command voltage drives: "
                     + ("both coils of the differential pair in series (twice one coil's values)."
                        if actuator.arrangement == "differential" else "the one coil."))
    export_json(K, out / "controller.json", result.kind, result.settings)
    files.append(out / "controller.json")
    sec.files(["controller.json"], "Controller (continuous time, u = -K y)")
    poles = np.asarray(result.closed_loop_poles)
    slow = poles[np.argsort(-poles.real)][:8]
    sec.table(["closed-loop pole", "real [1/s]", "imaginary [rad/s]", "damping ratio"],
              [[k + 1, float(z.real), float(z.imag), float(-z.real / abs(z)) if abs(z) > 0 else 0.0]
               for k, z in enumerate(slow)],
              caption="the eight closed-loop poles nearest the imaginary axis (the slowest to decay)")
    open_poles = poles_of(P)    # (python-control's poles(), computed once per state matrix)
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
    figure = save_figure(files, out / "control_bode.png", plots.bode(omega, curves, ["plant", "controller", "loop K P"],
                                                             title="plant, controller and loop", band_hz=band_hz))
    sec.figure(figure, "Frequency responses (largest singular value for several inputs or outputs)"
               + _shaded(band_hz) + ".")
    bar.update(1)
    closed = ct.feedback(P, K)
    t = np.linspace(0.0, 5.0 / max(-np.max(poles.real), 1e-3), 2000)
    t = t[t <= 2.0]
    if t.size < 200:  # a slowly decaying or unstable loop: two seconds
        t = np.linspace(0.0, 2.0, 2000)
    # the first sensor's response to an impulse at the first actuator (summed over the modes where they are
    # well conditioned)
    y_open = impulse_response(P, 0, t=t)["outputs"][:, 0]
    y_closed = impulse_response(closed, 0, t=t)["outputs"][:, 0]
    from ..closedloop.responses import command_unit

    unit = command_unit(study.actuators[0])[0]
    sensor = study.sensors[0]
    measured = "m" if sensor.measures == "position" else "m/s"
    # a sensor's output unit is not part of a study: the measured unit at gain 1, else "output units"
    fig = plots.time_histories([{"ylabel": f"sensor 0 output\n[{measured if sensor.gain == 1.0 else 'output units'}]",
                                 "curves": [(t, y_open, "open loop"), (t, y_closed, "closed loop")]}],
                               title=f"{name}: impulse of 1 {unit} s at actuator 0")
    figure = save_figure(files, out / "control_impulse.png", fig)
    sec.figure(figure, f"Impulse response from actuator 0 (1 {unit} s of its command) to sensor 0 (its output, "
                       + (f"in {measured}" if sensor.gain == 1.0 else f"gain {sensor.gain:g} output units per "
                                                                         f"{measured}") + "), open loop (grey, wide) "
                       "and closed loop (the loop u = -K y with the impulse added to u); linear, so its size scales "
                       "with the impulse's: the limits of the linear model are judged on the disturbance responses "
                       "below.")
    bar.update(1)
    bar.close()
    if result.stable:
        _closed_loop_responses(sec, study, result, out, files, (omega, P_jw, K_jw, loop_jw), band_hz,
                               (findings, name), progress=label and f"{label}: closed-loop responses")
    else:
        sec.text("The closed loop is unstable: no disturbance, noise or effort responses.", "warning")


def _shaded(band_hz):
    """The caption's note on the shaded region."""
    if band_hz is None:
        return ""
    return f"; shaded: above the converged band ({band_hz:.4g} Hz), where the model's modes are not the blade's"


def _beyond_caption(flags, over=None):
    """The caption's note on the responses beyond the limits of the linear model (``flags``: :func:`beyond_flags`)."""
    found = [sentence for _, sentence in flags["deflection"] + flags["command"]]
    if not found:
        return ""
    return ("; red !: beyond the linear model" + (f" ({over})" if over else "") + ", where its response is not the "
            "blade's: " + "; ".join(found))


def _performance_points(study):
    """The sensor points, then the actuator points not among them (the gaps are checked there)."""
    points = [s.at for s in study.sensors]
    for a in study.actuators:
        if not any(np.allclose(np.atleast_1d(a.at), np.atleast_1d(p), rtol=0, atol=1e-12) for p in points):
            points.append(a.at)
    return points


def _limit_levels(model, point, command_unit=None):
    """Limits drawn on a time history: of the deflection at ``point``, or of a current command of actuator 0."""
    from ..closedloop.linear_limits import actuator_limits, point_limits

    if point is not None:
        found = point_limits(model, point)
    elif command_unit == "A":
        found = actuator_limits(model.actuators[0])["coil current"]
    else:
        found = []
    return [(x.value, f"limit: {x.what}") for x in found if math.isfinite(x.value)]


#: a loop that moves no resonant peak by this much [dB] barely acts on the blade
IDLE_LOOP_DB = 0.1


def _idle_loop(sec, summary, reductions):
    """Warn (and flag ``summary``'s loop) when the loop moves no resonant peak by :data:`IDLE_LOOP_DB`.

    ``reductions`` are the peak reductions [dB] of every disturbance-deflection pair. A controller whose
    weights do not match the plant's scale (a sensor gain of 1 per metre against millimetre deflections, a
    command in newtons) can come out of a synthesis stable and with b(P, K) near 1 while doing nothing.
    """
    changes = np.abs(np.concatenate([np.ravel(r) for r in reductions])) if reductions else np.zeros(0)
    changes = changes[~np.isnan(changes)]   # an undecided peak says nothing either way (inf: it moved)
    if not changes.size or changes.max() >= IDLE_LOOP_DB:
        return
    text = (f"the loop changes no resonant peak of the deflection by as much as {IDLE_LOOP_DB:g} dB (at most "
            f"{changes.max():.2g} dB): the controller barely acts on the blade; check its weights against the "
            "plant's scale (the sensor gain, the actuator's units)")
    sec.text("Warning: " + text[0].upper() + text[1:] + ".", "warning")
    if summary[0] is not None:
        summary[0].flag(text, loop=summary[1])


def _closed_loop_responses(sec, study, result, out, files, bode, band_hz=None, summary=(None, "controller"),
                           progress=False):
    """Disturbance, noise and effort responses, open loop against closed loop (:mod:`sawblade.responses`).

    ``bode`` is ``(omega, P, K, P K)``: frequencies [rad/s] and the responses
    of the plant, the controller and the loop already evaluated on them;
    ``summary`` is ``(findings, controller name)``, for the limits' flags.
    """
    from .. import plots
    from ..closedloop.linear_limits import limit_rows
    from ..closedloop.responses import closed_loop_analysis, frequency_response, singular_values

    model = study.model()
    points = [d.at for d in study.disturbances] or [a.at for a in study.actuators]
    intensity = float(result.settings.get("process_noise") or 1.0)
    performance = _performance_points(study)
    a = closed_loop_analysis(model, result.controller, points, intensity=intensity, performance=performance,
                             progress=progress)
    maps, omega = a["maps"], a["omega"]
    z, d, u, noises = maps["deflections"], maps["disturbances"], maps["commands"], maps["noises"]
    at_z = [position_label(p) for p in performance]
    at_d = [position_label(p) for p in points]
    units = maps["command_units"]
    pairs = [(j, i) for i in d for j in z][:4]
    limit_table = limit_rows(a, model, at_z)     # the figures flag what the table marks BEYOND

    # -- sinusoidal disturbances: frequency response and peak reduction
    labels = [f"w at {at_z[j]} / force at {at_d[i]}" for j, i in pairs]
    fig = plots.disturbance_response(omega, np.column_stack([a["open_response"][:, j, i] for j, i in pairs]),
                                     np.column_stack([a["closed_response"][:, j, i] for j, i in pairs]),
                                     labels, a["resonances"], title="deflection per unit disturbance force",
                                     band_hz=band_hz)
    name = save_figure(files, out / "control_disturbance.png", fig)
    sec.text("Sinusoidal disturbances: the steady-state deflection amplitude per unit force amplitude is the "
             "frequency response from the disturbance force to the deflection at the sensor points, open loop "
             "(u = 0) and closed loop; the table compares the resonant peaks.")
    sec.figure(name, "Deflection per unit disturbance force [dB re 1 m/N]; dotted: open-loop resonances"
               + _shaded(band_hz) + ".")
    rows = []
    for j, i, peaks in a["peaks"][:4]:
        for k, f in enumerate(peaks["frequency"]):
            if np.isfinite(peaks["open_peak"][k]):
                rows.append([f"{at_z[j]} / {at_d[i]}", k + 1, float(f / (2 * np.pi)), float(peaks["open_peak"][k]),
                             float(peaks["closed_peak"][k]), float(peaks["reduction_db"][k])])
    sec.table(["deflection / force", "resonance", "frequency [Hz]", "open-loop peak [m/N]",
               "closed-loop peak [m/N]", "peak reduction [dB]"], rows,
              caption="resonant peaks of the disturbance-to-deflection response (positive: lowered by the loop); "
                      "the highest local maximum in each resonance's band (closed loop without one: the gain at "
                      "the open-loop peak); a resonance without an open-loop one (its gain only rises into a "
                      "neighbour's peak) is left out")
    first = a["peaks"][0][2]
    shown = np.flatnonzero(np.isfinite(first["open_peak"]))
    if shown.size:
        k = int(shown[0])
        sec.text(f"The loop changes the first resonant peak ({first['frequency'][k] / (2 * np.pi):.4g} Hz, "
                 f"resonance {k + 1}) of the deflection at {at_z[0]} per force at {at_d[0]} by "
                 f"{-first['reduction_db'][k]:+.3g} dB.")
    _idle_loop(sec, summary, [peaks["reduction_db"][np.isfinite(peaks["open_peak"])] for _, _, peaks in a["peaks"]])
    s = a["sinusoid"]
    f_hz = s["frequency"] / (2 * np.pi)
    so, sc = s["open"], s["closed"]
    j0 = int(z[0])
    flags = beyond_flags(limit_table, "sinusoid")
    fig = plots.time_histories([
        {"ylabel": "deflection [m]", "curves": [(so["time"], so["outputs"][:, j0], "open loop"),
                                                (sc["time"], sc["outputs"][:, j0], "closed loop")],
         "levels": ([(so["amplitude"][j0], "open-loop steady amplitude"),
                     (sc["amplitude"][j0], "closed-loop steady amplitude")] if a["open_stable"] else [])
         + _limit_levels(model, performance[0]), "flags": [f for f, _ in flags["deflection"]]},
        {"ylabel": f"command u [{units[0]}]", "curves": [(sc["time"], sc["outputs"][:, int(u[0])], "closed loop")],
         "levels": _limit_levels(model, None, units[0]), "flags": [f for f, _ in flags["command"]]},
    ], title=f"1 N sinusoidal force at {at_d[0]}, {f_hz:.4g} Hz")
    name = save_figure(files, out / "control_sinusoid.png", fig)
    settle = [x["settling_time"][j0] for x in (sc, so)]
    sec.text(f"A 1 N sinusoidal force at {at_d[0]} at the first natural frequency ({f_hz:.4g} Hz), from rest: "
             f"the steady-state deflection amplitude at {at_z[0]} is {sc['amplitude'][j0]:.4g} m closed loop"
             + (f" (within 2 % after {settle[0]:.3g} s)" if np.isfinite(settle[0]) else "")
             + (f" and {so['amplitude'][j0]:.4g} m open loop" if a["open_stable"] else "; the open loop is unstable")
             + (f" (within 2 % after {settle[1]:.3g} s)." if np.isfinite(settle[1]) else "."))
    sec.figure(name, "Deflection and command under a sinusoidal disturbance force, from rest; dashed: the "
                     "steady-state amplitude |T(j omega)|; red dotted: the limits of the linear model"
               + _beyond_caption(flags) + ".")

    # -- random disturbances
    r = a["random"]
    rc, ro = r["closed"], r["open"]
    if rc is not None:
        window = min(rc["duration"], 50 * 2 * np.pi / a["sinusoid"]["frequency"])
        keep = rc["time"] <= window
        curves = ([(ro["time"][keep], ro["outputs"][keep, j0], "open loop")] if ro is not None else []) \
            + [(rc["time"][keep], rc["outputs"][keep, j0], "closed loop")]
        levels = ([(ro["rms"][j0], "open-loop RMS")] if ro is not None else []) + [(rc["rms"][j0], "closed-loop RMS")]
        flags = beyond_flags(limit_table, "random")
        fig = plots.time_histories([
            {"ylabel": "deflection [m]", "curves": curves, "levels": levels + _limit_levels(model, performance[0]),
             "flags": [f for f, _ in flags["deflection"]]},
            {"ylabel": f"command u [{units[0]}]", "curves": [(rc["time"][keep], rc["outputs"][keep, int(u[0])],
                                                              "closed loop")],
             "levels": [(rc["rms"][int(u[0])], "closed-loop RMS")] + _limit_levels(model, None, units[0]),
             "flags": [f for f, _ in flags["command"]]},
        ], title=f"white disturbance forces of intensity {intensity:g} N^2 s")
        name = save_figure(files, out / "control_random.png", fig)
        sec.text(f"Random disturbances: independent white forces of intensity W = {intensity:g} N^2 s at each "
                 f"disturbance point (the controller's process_noise, else 1 N^2 s), simulated exactly at the "
                 f"samples (seed {rc['seed']}, {rc['duration']:.4g} s sampled every {rc['step']:.3g} s, started in "
                 "the stationary state). The RMS of each record is compared with the H2-norm prediction "
                 "RMS^2 = W ||T||_2^2 (the relative standard deviation of a simulated RMS is sqrt(tau_c / 2T), "
                 "tau_c the output's correlation time).")
        sec.figure(name, f"The first {window:.3g} s of the random records; dashed: RMS over the whole record; "
                         "red dotted: the limits of the linear model" + _beyond_caption(flags, "over the whole record")
                   + ".")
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

    # -- the responses against the limits of the linear model
    sec.text("Limits of the linear model: each response's peak and RMS against the actuators' gaps, bias currents "
             "and saturation and the sensors' ranges, with the disturbance level at which the limit is reached.")
    limits_table(sec, summary[0], a, model, at_z, summary[1], rows=limit_table)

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
                                  labels=[result.kind], title="closed loop from sensor noise", band_hz=band_hz)
    name = save_figure(files, out / "control_noise.png", fig)
    sec.text("Sensor noise: the closed-loop gain from the noise added to the sensor outputs to the commands "
             "(K S, equal to |K| where the loop gain is small) and to the deflections (the complementary "
             "sensitivity seen at the blade); with the sensors' noise intensities the H2 norms predict the RMS "
             "the noise causes.")
    sec.figure(name, "Noise to command and noise to deflection (largest singular value); dotted: |K|"
               + _shaded(band_hz) + ".")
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
                                    ["plant P", "controller K", "loop P K"], title="singular values", band_hz=band_hz)
    name = save_figure(files, out / "control_sigma.png", fig)
    sec.figure(name, "Largest (solid) and smallest (dashed) singular values of the plant, the controller and the "
                     "loop broken at the sensors (one input and output: the gain)" + _shaded(band_hz) + ".")
