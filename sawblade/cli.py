"""The ``sawblade`` command: a thin layer over the library.

Exit status: 0 success, 2 bad study file or arguments (one line on standard
error naming the problem), 1 numerical failure (with its reason). With
``--json`` a command prints exactly one JSON object on standard output;
progress bars and warnings go to standard error.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import warnings

import numpy as np

from .errors import NumericalError, SawbladeWarning, StudyError
from .files import check_output_file, check_output_folder
from .optional import hidden, write_netcdf
from .output_paths import figure_file, outputs_are_not_inputs, writing
from .units import position_label

__all__ = ["main"]


class _StoreOnce(argparse.Action):
    """``store`` that refuses an option given twice (the second would silently replace the first)."""

    def __call__(self, parser, namespace, values, option_string=None):
        if getattr(namespace, f"_given_{self.dest}", False):
            raise StudyError(f"{option_string} given twice ({getattr(namespace, self.dest)!r}, then {values!r}); "
                             f"{parser.prog} takes it once")
        setattr(namespace, f"_given_{self.dest}", True)
        setattr(namespace, self.dest, values)


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.register("action", None, _StoreOnce)   # the default action of every option
        self.register("action", "store", _StoreOnce)

    def error(self, message):
        raise StudyError(f"{self.prog}: {message}")


def _parser():
    p = _Parser(prog="sawblade", description="Vibration analysis and control of bandsaw blades and moving bands.")
    p.add_argument("--version", action="version", version=f"sawblade {_version()}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def command(name, help_text):
        c = sub.add_parser(name, help=help_text, description=help_text)
        c.add_argument("file", help="study file (TOML)")
        c.add_argument("--json", action="store_true", help="print one JSON object on standard output")
        return c

    c = command("modes", "Eigenvalues, frequencies and damping at the operating point.")
    c.add_argument("--modes", type=int, default=6, help="number of modes (default 6)")
    c.add_argument("--error-estimate", action="store_true",
                   help="add a relative error estimate per mode (against a model with more terms)")

    c = command("sweep", "Eigenvalues over a parameter, with modes tracked through crossings.")
    c.add_argument("--over", required=True, metavar="NAME=START:STOP:COUNT",
                   help="parameter and range: speed, tension, eta, xi, load.K.value or any numeric dotted key")
    c.add_argument("--modes", type=int, default=6, help="number of tracked modes (default 6)")
    c.add_argument("--out", help="write the results as NetCDF")
    c.add_argument("--plot", help="write a Campbell diagram (PNG)")

    c = command("converge", "Eigenvalues against the number of terms, for each basis.")
    c.add_argument("--terms", required=True, metavar="A:B[:STEP]", help="range of numbers of terms")
    c.add_argument("--modes", type=int, default=6, help="number of modes (default 6)")
    c.add_argument("--bases", default=None, help="comma-separated bases (default polynomial,sine; polynomial "
                                                 "where an [[end]] clamps or frees an end)")
    c.add_argument("--out", help="write the results as NetCDF")
    c.add_argument("--plot", help="write a convergence plot (PNG)")

    command("plant", "The open-loop plant from actuator forces to sensor outputs (state space).")

    c = command("run", "Run every analysis the study lists (or every study a [campaign] file lists); write NetCDF, "
                       "PNG figures and an HTML report.")
    c.add_argument("--out", default="sawblade-report", help="output folder (default sawblade-report); the "
                                                             "[robustness] grids are saved there point by point and "
                                                             "resumed when the run is repeated")
    c.add_argument("--scheduler", metavar="ADDRESS", help="dask.distributed scheduler (tcp://host:8786) for the "
                                                          "[robustness] grids (default: this process)")
    c.add_argument("--workers", type=int, default=None, metavar="N",
                   help="studies of a [campaign] run at once, one process each (default: one per usable core)")

    c = command("design", "Synthesise the study's [controller] (u = -K y); print its order, gamma, closed-loop "
                          "poles and stability margin b(P, K).")
    c.add_argument("--out", metavar="K.json", help="write the controller (continuous, u = -K y; and discrete "
                                                   "when the [controller] has a sample_rate)")
    c.add_argument("--name", help="which [[controller]] (by name; default the first)")
    c.add_argument("--header", metavar="K.h", help="also write the discrete controller as a C header (needs the "
                                                   "[controller] sample_rate; a scheduled one: its table per grid "
                                                   "speed, interpolated on the measured speed)")

    c = command("analyse", "A controller in closed loop with the study's plant: stability, poles, H2 norm per "
                           "disturbance, b(P, K) and the nu-gap to the plant of FILE, over a parameter.")
    c.add_argument("--controller", metavar="K.json", help="controller written by sawblade design (required unless "
                                                          "--certify is given: then the open loop is certified)")
    c.add_argument("--over", metavar="NAME=START:STOP:COUNT", action="append",
                   help="parameter and range (default: the operating point alone); repeat for a Cartesian grid")
    c.add_argument("--out", metavar="F.nc", help="write the results as NetCDF, point by point (an interrupted "
                                                 "run resumes when repeated)")
    c.add_argument("--scheduler", metavar="ADDRESS", help="dask.distributed scheduler (tcp://host:8786); "
                                                          "default: this process")
    c.add_argument("--certify", metavar="NAME=START:STOP", action="append",
                   help="decide stability for every value of NAME in the closed interval (not only at samples: "
                        "exact crossings, MODEL.md section 7), at the study's values of the other parameters or at "
                        "each point of the --over grid; repeat for several intervals")

    c = sub.add_parser("init", help="Write a commented starting study file.",
                       description="Write a commented starting study file: a narrow blade (beam, with an actuator, "
                                   "a sensor and a controller), a wide blade (plate) or a multispan wide blade "
                                   "(wheel to wheel, two guides, a cutting load).")
    c.add_argument("template", choices=("narrow", "wide", "multispan"), help="which starting study")
    c.add_argument("--out", metavar="FILE", help="write it to FILE (refused if FILE exists); default: standard output")
    c.add_argument("--json", action="store_true", help="print one JSON object on standard output")

    c = command("simulate", "A time simulation of the band through a speed ramp (MODEL.md section 7), open loop or "
                            "with a controller (u = -K y), under the study's disturbances; peak and RMS deflection, "
                            "peak command against the actuator limits, and whether the response grows.")
    c.add_argument("--ramp", required=True, metavar="speed=START:STOP:SECONDS",
                   help="a linear speed ramp from START to STOP m/s in SECONDS s (the study's other parameters fixed)")
    c.add_argument("--hold", type=float, default=0.0, metavar="SECONDS", help="then hold STOP for SECONDS (default 0)")
    c.add_argument("--controller", metavar="K.json", help="controller written by sawblade design (default: open loop)")
    c.add_argument("--modes", type=int, metavar="N", help="keep the lowest N stationary modes of the blade (default: "
                                                          "every coordinate; the time step follows the highest "
                                                          "frequency kept)")
    c.add_argument("--step", type=float, metavar="SECONDS", help="largest time step (default: 8 per period of the "
                                                                 "highest frequency kept)")
    c.add_argument("--out", metavar="DIR|F.nc", help="write the histories as NetCDF and a start-up figure (PNG): "
                                                     "F.nc and F.png, or ramp.nc and ramp.png in the folder DIR")
    return p


def _version():
    from .version import __version__

    return __version__


def _emit(args, payload, text):
    if args.json:
        json.dump(payload, sys.stdout, allow_nan=False, default=_jsonable)
        sys.stdout.write("\n")
    else:
        print(text)
    sys.stdout.flush()  # a closed pipe (| head) shows here, inside main, not at exit


def _quiet_stdout():
    """After a closed pipe: send what is left of standard output nowhere, so that exit is quiet."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # no real file descriptor (captured output)
        pass


def _check_controllers(study):
    """Every ``[controller]`` table checked (a typo refused) by every command, not only ``design``."""
    from .study import controller_settings

    for item in getattr(study, "studies", None) or (study,):
        for k, table in enumerate(item.controllers):
            label = "[controller]" if len(item.controllers) == 1 else f"[[controller]] {k} ({table.get('name')!r})"
            try:
                controller_settings(table, label)
            except StudyError as error:
                raise StudyError(f"{item.source}: {error}") from None


def _cmd_init(args):
    from pathlib import Path

    from .studies.templates import template

    text = template(args.template)
    if args.out is None:
        return {"template": args.template, "study": text}, text.rstrip("\n")
    target = Path(args.out)
    check_output_file("--out", args.out)   # an empty name, a folder, a device: each by what it is
    from .files import create_text

    try:
        create_text(target, text)   # whole or not at all (a full disk leaves no half study file)
    except FileExistsError:
        raise StudyError(f"--out {args.out!r}: already exists (init never overwrites a file; choose another "
                         "name)") from None
    except OSError as error:
        raise StudyError(f"--out {args.out!r}: cannot write there ({error.strerror or error})") from None
    return {"template": args.template, "out": str(target)}, f"{args.template} study written to {target}"


def _jsonable(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _clean(value):
    """Replace non-finite floats by None so the JSON stays valid."""
    if isinstance(value, float):
        return value if np.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    return value


def _positive(name, value):
    from .bounds import MAX_MODES, brief

    if value < 1:
        raise StudyError(f"--{name} = {brief(value)}: must be >= 1 (allowed range is [1, {MAX_MODES}])")
    if value > MAX_MODES:
        raise StudyError(f"--{name} = {brief(value)}: allowed range is [1, {MAX_MODES}]")
    return value


def _scheduler(address):
    """Refuse a malformed dask scheduler address, or one given without dask installed."""
    import re

    if address is None:
        return None
    text = address.strip()
    match = re.fullmatch(r"(?:(tcp|tls|ucx|ws|wss|inproc)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.\-]+)(?::(\d{1,5}))?/?",
                         text)
    if not match or (match.group(3) is not None and not 0 < int(match.group(3)) < 65536) \
            or (match.group(1) is None and match.group(3) is None):
        raise StudyError(f"--scheduler {address!r}: expected a dask scheduler address such as tcp://host:8786 "
                         "(a port in [1, 65535])")
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise StudyError(f"--scheduler {address!r}: needs dask.distributed, which is not installed "
                         "(pip install 'sawblade[dask]')") from None
    return text


def _cmd_modes(args, study):
    from .studies.run import modes_summary

    summary, _ = modes_summary(study.model(), _positive("modes", args.modes), args.error_estimate)
    lines = [f"{'mode':>4} {'freq [Hz]':>12} {'freq [rad/s]':>13} {'growth [1/s]':>13} {'zeta':>10}  stability"
             + ("  error est." if args.error_estimate else "")]
    for k in range(len(summary["frequencies_hz"])):
        line = (f"{k + 1:4d} {summary['frequencies_hz'][k]:12.6g} {summary['frequencies_rad_s'][k]:13.6g} "
                f"{summary['growth_rates'][k]:13.4g} {summary['damping_ratios'][k]:10.4g}  {summary['stability'][k]}")
        if args.error_estimate:
            line += f"  {summary['error_estimate'][k]:.2e}"
        lines.append(line)
    crit = summary["critical_speed_m_s"]
    lines.append("critical speed: " + ("none" if crit is None else f"{crit:.6g} m/s"))
    return summary, "\n".join(lines)


def _parse_over(text, study=None):
    """``NAME=START:STOP:COUNT`` as ``(name, values)``; with a study, every value checked as the file's would be."""
    from .bounds import MAX_COUNT
    from .studies.run import parse_range

    if "=" not in text:
        raise StudyError(f"--over {text!r}: expected NAME=START:STOP:COUNT")
    name, rng = text.split("=", 1)
    numbers = parse_range(rng, f"--over {name.strip()}")
    if len(numbers) != 3 or numbers[2] != int(numbers[2]) or numbers[2] < 2:
        raise StudyError(f"--over {text!r}: expected NAME=START:STOP:COUNT with COUNT an integer >= 2")
    if numbers[2] > MAX_COUNT:
        raise StudyError(f"--over {text!r}: COUNT = {int(numbers[2])}; allowed range is [2, {MAX_COUNT}]")
    if numbers[0] == numbers[1]:
        raise StudyError(f"--over {text!r}: START and STOP are both {numbers[0]:g}")
    values = np.linspace(numbers[0], numbers[1], int(numbers[2]))
    if study is not None:
        study.check_values(name.strip(), values, f"--over {text}")
    return name.strip(), values


def _cmd_sweep(args, study):
    from .studies.run import sweep_study
    from .sweep import eigenvalues_of, sweep_table

    modes = _positive("modes", args.modes)
    name, values = _parse_over(args.over, study)
    check_output_file("--out", args.out, "netcdf")
    figure_file("--plot", args.plot)
    ds = sweep_study(study, name, values, modes, progress=None)
    if args.out:
        with writing("--out", args.out):
            write_netcdf(ds, args.out)
    if args.plot:
        from .convergence import estimated_band
        from .plots import campbell, save

        # shaded above the band where the operating point's modes are converged, as the report's diagrams are
        band = estimated_band(study.model(), study.analysis.band_tolerance)
        with writing("--plot", args.plot):
            save(campbell(ds, title=f"{name} sweep", band_hz=band.frequency_hz), args.plot)
    lam = eigenvalues_of(ds)
    key = ds.attrs["parameter"]
    payload = {
        "parameter": name,
        "units": ds[key].attrs.get("units"),
        "values": values.tolist(),
        "eigenvalues": [[[float(z.real), float(z.imag)] for z in row] for row in lam],
        "frequencies_rad_s": lam.imag.tolist(),
        "frequencies_hz": (lam.imag / (2 * np.pi)).tolist(),
        "instability": ds["instability"].values.tolist(),
    }
    return payload, sweep_table(ds, name)


def _cmd_converge(args, study):
    from .convergence import MAX_COMPARED_TERMS, convergence
    from .studies.run import parse_range

    numbers = parse_range(args.terms, "--terms", integer=True)
    if len(numbers) not in (2, 3) or numbers[0] < 1 or numbers[1] < numbers[0]:
        raise StudyError(f"--terms {args.terms!r}: expected A:B[:STEP] with 1 <= A <= B")
    if numbers[1] > MAX_COMPARED_TERMS:   # the reference has about 1.5 B terms, within the bound of a model's
        raise StudyError(f"--terms {args.terms!r}: B = {numbers[1]}; allowed range is [1, {MAX_COMPARED_TERMS}] "
                         "(the reference model has about 1.5 B terms)")
    step = numbers[2] if len(numbers) == 3 else 1
    if step < 1:
        raise StudyError(f"--terms {args.terms!r}: STEP must be >= 1")
    terms = list(range(numbers[0], numbers[1] + 1, step))
    model = study.model()
    held = getattr(model, "end_kinds", ("pinned", "pinned")) == ("pinned", "pinned")
    if args.bases is None:
        args.bases = "polynomial,sine" if held else "polynomial"   # sines hold pinned ends only
    bases = [b.strip() for b in args.bases.split(",")]
    if not any(bases):
        raise StudyError(f"--bases {args.bases!r}: give at least one basis (allowed: polynomial, sine)")
    for b in bases:
        if b not in ("polynomial", "sine"):
            raise StudyError(f"--bases {args.bases!r}: {b!r} is not a basis (allowed: polynomial, sine)")
    if len(set(bases)) != len(bases):
        raise StudyError(f"--bases {args.bases!r}: a basis is listed twice (allowed: polynomial, sine, each once)")
    bases = tuple(bases)
    if not held and "sine" in bases:
        raise StudyError(f"--bases {args.bases!r}: sines hold pinned ends only, and this study's [[end]] tables "
                         "clamp or free an end; use --bases polynomial")
    modes = _positive("modes", args.modes)
    check_output_file("--out", args.out, "netcdf")
    figure_file("--plot", args.plot)
    ds = convergence(model, terms, bases, modes)
    if args.out:
        with writing("--out", args.out):
            write_netcdf(ds, args.out)
    if args.plot:
        from .convergence import ROUNDING_ERROR
        from .plots import convergence_plot, save

        with writing("--plot", args.plot):   # with the tolerance below which a mode counts as converged
            save(convergence_plot(ds, tolerance=study.analysis.band_tolerance, rounding=ROUNDING_ERROR), args.plot)
    payload = {
        "terms": ds["terms"].values.tolist(),
        "bases": list(bases),
        "reference_terms": int(ds.attrs["reference_terms"]),
        "reference_frequencies_rad_s": ds["reference_frequency"].values.tolist(),
        "frequencies_rad_s": {b: ds["frequency"].sel(basis=b).values.tolist() for b in bases},
        "relative_error": {b: ds["relative_error"].sel(basis=b).values.tolist() for b in bases},
    }
    rows = [f"relative error of each mode's eigenvalue against the {ds.attrs['reference_basis']} model with "
            f"{payload['reference_terms']} terms; -: the model has fewer modes"]
    for b in bases:
        rows.append(f"{b}: terms, then modes 1..{ds.sizes['mode']}")
        for n in ds["terms"].values:
            err = ds["relative_error"].sel(basis=b, terms=n).values
            rows.append(f"  {n:5d} " + " ".join(f"{e:9.2e}" if np.isfinite(e) else f"{'-':>9}" for e in err))
    return payload, "\n".join(rows)


def _cmd_plant(args, study):
    from .plant import plant

    if not study.actuators or not study.sensors:
        raise StudyError(f"{study.source}: the plant needs at least one [[actuator]] and one [[sensor]]")
    P = plant(study.model())
    units = {"force": "N", "second_order": "N", "electromagnet": None}
    inputs = []
    for k, a in enumerate(study.actuators):
        unit = units[a.model] or ("A" if a.drive == "current" else "V")
        inputs.append(f"actuator[{k}] {a.model} command [{unit}]")
    outputs = [f"sensor[{k}] {s.measures} x gain {s.gain:g}" for k, s in enumerate(study.sensors)]
    payload = {"A": P.A.tolist(), "B": P.B.tolist(), "C": P.C.tolist(), "D": P.D.tolist(),
               "inputs": inputs, "outputs": outputs, "states": P.nstates}
    text = (f"plant: {P.nstates} states, {P.ninputs} inputs, {P.noutputs} outputs\n"
            f"inputs: {', '.join(inputs)}\noutputs: {', '.join(outputs)}")
    return payload, text


def _announce_campaign(args):
    """Check a campaign run's options and say at once what it does, before its studies are read (reading them
    loads pint and the analyses: a second or more)."""
    from .study.campaign import campaign_plan, campaign_table, campaign_workers

    if args.workers is not None and args.workers < 1:
        raise StudyError(f"--workers {args.workers}: must be at least 1")
    scheduler = _scheduler(args.scheduler)
    check_output_folder("--out", args.out)
    count = len(campaign_table(args.file)[1])
    plan = campaign_plan(args.file, count, campaign_workers(count, scheduler, args.workers))
    if plan:
        print(plan, file=sys.stderr, flush=True)


def _cmd_run(args, study):
    from .study import Campaign

    from .study.controllers import check_mode_counts

    scheduler = _scheduler(args.scheduler)
    for each in study.studies if isinstance(study, Campaign) else (study,):
        check_mode_counts(each)   # before the folder is made or probed
    check_output_folder("--out", args.out)
    if isinstance(study, Campaign):
        from .studies.campaign import run_campaign

        with writing("--out", args.out):
            result = run_campaign(study, args.out, scheduler=scheduler, workers=args.workers, announce=False)
    else:
        from .studies.run import run_study

        with writing("--out", args.out):
            result = run_study(study, args.out, scheduler=scheduler)
    text = f"report: {result['report']}\n" + "\n".join(f"  {f}" for f in result["files"])
    return result, text


def _cmd_design(args, study):
    from .studies.designs import design

    from .robust.margins import format_gain_ranges, loop_margins

    if args.header is not None:  # refused before anything is designed or written
        from .study import controller_settings, controller_table

        if controller_settings(controller_table(study, args.name), study.source).get("sample_rate") is None:
            raise StudyError(f"--header {args.header!r}: needs controller.sample_rate (the header holds the "
                             "discrete controller)")
    check_output_file("--out", args.out, "controller")
    if args.header is not None:
        check_output_file("--header", args.header, "header")
    result = design(study, name=args.name)
    payload = result.summary()
    margins = loop_margins(result.plant, result.controller)
    margins.pop("stable")  # the design's own verdict, from the same closed-loop poles
    payload.update(margins)
    if args.out:
        from .control.discrete import export_json

        with writing("--out", args.out):
            export_json(result.controller, args.out, result.kind, result.settings,
                        sample_rate=result.settings.get("sample_rate"), prewarp=result.settings.get("prewarp"),
                        schedule=result.schedule)
        payload["out"] = args.out
    if args.header is not None:
        with writing("--header", args.header):
            payload["header"] = _write_header(result, args.header)
    poles = result.closed_loop_poles
    slowest = poles[np.argmax(poles.real)] if poles.size else None
    lines = [f"{result.kind} controller: order {result.order}, u = -K y"]
    if result.gamma is not None:
        lines.append(f"gamma = {result.gamma:.6g} (gamma_min = {result.gamma_min:.6g})")
    lines.append(f"closed loop with the full plant: {'stable' if result.stable else 'UNSTABLE'}, {poles.size} poles"
                 + ("" if slowest is None else f", rightmost at {slowest.real:.6g} {slowest.imag:+.6g}j 1/s")
                 + "; the slowest:")
    upper = poles[poles.imag >= 0]
    for z in upper[np.argsort(-upper.real, kind="stable")][:6]:
        lines.append(f"  pole {z.real:12.6g} {z.imag:+13.6g}j 1/s ({abs(z.imag) / (2 * np.pi):10.4g} Hz, "
                     f"zeta {-z.real / max(abs(z), 1e-300):.3g})")
    lines.append(f"stability margin b(P, K) = {result.stability_margin:.6g}")
    reduced = payload.get("reduction_result")
    if reduced:
        bound = reduced["error_bound"]
        lines.append(f"reduced ({reduced['method']}) from {reduced['full_order']} to {reduced['order']} states: "
                     f"||K - K_r||_inf = {reduced['error']:.4g}"
                     + ("" if bound is None else f" (bound 2 sum of the discarded Hankel singular values: {bound:.4g})")
                     + f"; b(P, K) {reduced['stability_margin_full']:.4g} -> {reduced['stability_margin']:.4g} "
                       f"({reduced['margin_change']:+.3g})")
    if payload.get("margins_note"):
        lines.append(f"loop margins: none ({payload['margins_note']})")
    else:
        shown = {k: v for k, v in payload.items() if k in ("gain_margin", "phase_margin_deg", "disk_margin")}
        lines.append("loop margins: " + ", ".join(f"{k} = {v:.4g}" for k, v in shown.items() if v is not None))
    if "stabilising_gain_range" in payload and result.plant.ninputs == result.plant.noutputs == 1:
        lines.append("gain factors k > 0 for which u = -k K y is stable: "
                     + format_gain_ranges(payload["stabilising_gain_range"]))
    if args.out:
        lines.append(f"controller written to {args.out}")
    return payload, "\n".join(lines)


def _write_header(result, path):
    """``design --header``: the C header of the discretised controller (or of its schedule's table)."""
    from .control.discrete import discrete_schedule, discretise, export_c_header

    rate, prewarp = result.settings.get("sample_rate"), result.settings.get("prewarp")
    if rate is None:
        raise StudyError(f"--header {path}: needs controller.sample_rate (the header holds the discrete controller)")
    if result.schedule is not None:
        export_c_header(discrete_schedule(result.schedule, rate, prewarp=prewarp), path,
                        speeds=result.schedule.speeds)
    else:
        export_c_header(discretise(result.controller, rate, prewarp=prewarp), path)
    return path


def _read_controller(path):
    """The controller file of ``--controller PATH`` (:func:`~sawblade.control.discrete.load_json`); a folder, a
    missing file or a device, pipe or socket (which reading could wait on for ever) named as such."""
    import os

    from .control.discrete import load_json

    if os.path.isdir(path):
        raise StudyError(f"--controller {path!r}: is a folder; expected a controller file (K.json)")
    if not os.path.exists(path):
        raise StudyError(f"--controller {path!r}: no such file")
    if not os.path.isfile(path):
        raise StudyError(f"--controller {path!r}: is not a regular file (a device, pipe or socket); expected a "
                         "controller file (K.json)")
    return load_json(path)


def _cmd_analyse(args, study):
    from .studies.designs import analyse

    overs = [_parse_over(text, study) for text in (args.over or [])]
    names = [study.canonical(name) for name, _ in overs]
    if len(set(names)) != len(names):
        twice = sorted({n for n in names if names.count(n) > 1})
        raise StudyError(f"--over: {', '.join(twice)} is given twice (also through an alias such as speed and "
                         "operation.speed); give each parameter once")
    if args.controller is None:
        if not args.certify:
            raise StudyError("analyse: --controller K.json is required (or --certify NAME=START:STOP for the open "
                             "loop)")
        return _analyse_certify(args, study, None, overs)
    saved = _read_controller(args.controller)
    K = saved.get("scheduled", saved["K"])
    if args.certify:
        return _analyse_certify(args, study, K, overs)
    if "scheduled" in saved:
        if len(overs) > 1 or args.out or args.scheduler:
            raise StudyError(f"--controller {args.controller}: a scheduled controller is analysed over one --over "
                             "(no --out or --scheduler grids)")
        if not overs or study.canonical(overs[0][0]) != study.canonical("speed"):
            K = K(study.operation.speed)      # frozen at the study's speed
    _scheduler(args.scheduler)
    check_output_file("--out", args.out, "netcdf")
    if len(overs) > 1 or args.out or args.scheduler:
        return _analyse_grid(args, study, K, overs, {"kind": saved.get("kind"), "settings": saved.get("settings")})
    name, values = overs[0] if overs else (None, None)
    if hasattr(K, "breakpoints"):       # scheduled, over the speed: the frozen K(c) at each speed
        parts = [analyse(study, K(v), name, [v], where=args.controller) for v in values]
        payload = {key: ([x for part in parts for x in part[key]] if isinstance(parts[0][key], list)
                         else parts[0][key]) for key in parts[0]}
    else:
        payload = analyse(study, K, name, values, where=args.controller)
    rows = [f"{payload['parameter']:>14} {'stable':>7} {'b(P, K)':>10} {'nu-gap':>10}  H2 norm per disturbance"]
    for k, value in enumerate(payload["values"]):
        norms = " ".join(f"{h:.4g}" for h in payload["h2_norm"][k])
        rows.append(f"{value:14.6g} {str(payload['stable'][k]):>7} {payload['stability_margin'][k]:10.4g} "
                    f"{payload['nugap'][k]:10.4g}  {norms}")
    return payload, "\n".join(rows)


def _analyse_grid(args, study, K, overs, settings=None):
    """``analyse`` over a Cartesian grid: NetCDF point by point, optionally on dask."""
    from .grid import Grid
    from .studies.grids import robustness_grid

    if not overs:
        overs = [("speed", [study.operation.speed])]
    from .bounds import MAX_GRID_POINTS

    names = [name for name, _ in overs]
    points = int(np.prod([len(v) for _, v in overs]))
    if points > MAX_GRID_POINTS:
        raise StudyError(f"--over: {points} grid points; allowed: at most {MAX_GRID_POINTS}")
    grid = Grid(tuple(names), tuple(np.asarray(v, dtype=float) for _, v in overs))
    ds = robustness_grid(study, {args.controller: K}, grid, path=args.out, scheduler=args.scheduler,
                         settings={args.controller: settings})
    flat = ds.sel(controller=args.controller).stack(point=grid.names)
    payload = {"parameters": list(names), "values": [list(map(float, p)) for p in flat["point"].values],
               "stable": [bool(v) for v in flat["stable"].values],
               "h2_norm": flat["h2_norm"].transpose("point", "disturbance").values.tolist(),
               "stability_margin": flat["stability_margin"].values.tolist(),
               "nugap": ds["nugap"].stack(point=grid.names).values.tolist(),
               "spectral_abscissa": flat["spectral_abscissa"].values.tolist()}
    if args.out:
        payload["out"] = args.out
    rows = [" ".join(f"{n:>14}" for n in names) + f" {'stable':>7} {'b(P, K)':>10} {'nu-gap':>10}  H2 norm"]
    for k, point in enumerate(payload["values"]):
        rows.append(" ".join(f"{v:14.6g}" for v in point) + f" {str(payload['stable'][k]):>7} "
                    f"{payload['stability_margin'][k]:10.4g} {payload['nugap'][k]:10.4g}  "
                    + " ".join(f"{h:.4g}" for h in payload["h2_norm"][k]))
    if args.out:
        rows.append(f"written to {args.out}")
    return payload, "\n".join(rows)


def _parse_interval(text, study):
    from .studies.run import parse_range

    if "=" not in text:
        raise StudyError(f"--certify {text!r}: expected NAME=START:STOP")
    name, rng = text.split("=", 1)
    numbers = parse_range(rng, "--certify")
    if len(numbers) != 2 or not numbers[0] < numbers[1]:
        raise StudyError(f"--certify {text!r}: expected NAME=START:STOP with START < STOP")
    study.canonical(name.strip(), f"--certify {text}")  # an unknown name, named with its option
    return name.strip(), (float(numbers[0]), float(numbers[1]))


def _analyse_certify(args, study, K, overs):
    """``analyse --certify``: stability certified over each interval, at each point of the ``--over`` grid."""
    import itertools

    from .closedloop.certify import certify_stability
    from .study.parameters import check_acting

    intervals = [_parse_interval(text, study) for text in args.certify]
    scheduled = K is not None and hasattr(K, "breakpoints")
    if K is not None:
        from .closedloop.evaluator import check_controller

        check_controller(K(float(K.speeds[0])) if scheduled else K, study, args.controller)
    names = [n for n, _ in overs]
    for text, (name, (a, b)) in zip(args.certify, intervals):
        for value in (a, b):
            try:
                study.replace(name, value)  # every check of the study file
            except StudyError as error:   # before, named the file's key alone, not the option that gave it
                raise StudyError(f"--certify {text}: {error}") from None
        if study.canonical(name) in [study.canonical(n) for n, _ in overs]:
            raise StudyError(f"--certify {name}: the same parameter is also swept by --over")
        if [study.canonical(n) for n, _ in intervals].count(study.canonical(name)) > 1:
            raise StudyError(f"--certify {text}: {name} is certified by another --certify too (give each parameter "
                             "once, over the whole interval wanted)")
        # one that cannot change the loop's poles would be certified stable over any interval, saying nothing:
        # the open loop's are the model's eigenvalues, and no loop's depend on where a disturbance acts
        use = "modes" if K is None or study.canonical(name).startswith("disturbance.") else "loop"
        check_acting(study, name, use, names, where=f"--certify {name}")
    points = list(itertools.product(*[list(map(float, v)) for _, v in overs])) or [()]
    entries, rows = [], []
    for point in points:
        at = dict(zip(names, point))
        local = study
        for n, v in at.items():
            local = local.replace(n, v)
        model = local.model()
        for name, interval in intervals:
            if scheduled and study.canonical(name) == study.canonical("speed"):
                from .closedloop.scheduled import certify_schedule

                certificate = certify_schedule(model, K, interval)
            else:
                # a scheduled controller over another parameter: frozen at the study's speed
                certificate = certify_stability(model, K(model.parameters["speed"]) if scheduled else K, name,
                                                interval)
            entry = certificate.to_dict()
            if at:
                entry["at"] = at
            entries.append(entry)
            where = "".join(f", {n} = {v:g}" for n, v in at.items())
            verdict = "stable throughout" if entry["stable"] else "not stable throughout"
            ranges = ", ".join(f"[{lo:.10g}, {hi:.10g}]" for lo, hi in entry["stable_intervals"]) or "none"
            rows.append(f"{name} in [{interval[0]:g}, {interval[1]:g}]{where}: {verdict}; stable on {ranges}")
            for c in entry["crossings"]:
                rows.append(f"  {c['kind']} at {name} = {c['value']:.10g} ({c['frequency_rad_s'] / (2 * np.pi):.6g} Hz, "
                            f"{c['direction']})")
    what = "closed loop with " + args.controller if K is not None else "open loop"
    return {"certified": entries, "loop": "closed" if K is not None else "open"}, "\n".join([what] + rows)


#: what ``simulate --out DIR`` writes in DIR: the histories and their figure
RAMP_FILES = ("ramp.nc", "ramp.png")


def _cmd_simulate(args, study):
    from pathlib import Path

    from .closedloop.ramp import parse_ramp, simulate_ramp

    from .bounds import MAX_RAMP_SECONDS, check_number

    check_number("--hold", args.hold, 0.0, MAX_RAMP_SECONDS, unit="s")
    ramp = parse_ramp(args.ramp, hold=args.hold)
    study.check_values("operation.speed", (ramp.start, ramp.stop), f"--ramp {args.ramp}")
    if args.modes is not None:
        _positive("modes", args.modes)
    if args.step is not None and not (np.isfinite(args.step) and args.step > 0):
        raise StudyError(f"--step {args.step:g}: must be a positive number of seconds")
    K = None
    if args.controller is not None:
        from .closedloop.evaluator import check_controller

        saved = _read_controller(args.controller)
        check_controller(saved["K"], study, args.controller)
        K = saved.get("scheduled", saved["K"])   # a schedule is interpolated on the instantaneous speed
        if "scheduled" in saved:   # on its grid only
            from .bounds import check_within_grid

            check_within_grid(K.speeds, ramp.start, ramp.stop, f"--ramp {args.ramp}", f"controller {args.controller}")
    if args.out is not None:
        if Path(args.out).suffix == ".nc":
            check_output_file("--out", args.out)
        else:
            check_output_folder("--out", args.out, RAMP_FILES[0], "netcdf")
    result = simulate_ramp(study, ramp, K, modes=args.modes, step=args.step)
    payload = result.summary()
    if args.out:
        out = Path(args.out)
        if out.suffix == ".nc":
            data, figure = out, out.with_suffix(".png")
        else:
            out.mkdir(exist_ok=True)
            data, figure = (out / name for name in RAMP_FILES)
        ds = result.dataset()
        from .plots import ramp_response, save

        loop = "open loop" if K is None else f"with {args.controller}"
        with writing("--out", args.out):
            write_netcdf(ds, data)
            save(ramp_response(ds, title=f"speed {ramp.describe()}, {loop}"), figure)
        payload["out"] = [str(data), str(figure)]
    units = result.command_units
    lines = [f"{ramp.describe()} ({result.loop} loop): {result.steps} steps of up to {result.step:.3g} s "
             f"(highest frequency kept {result.highest_frequency:.4g} rad/s, {result.modes} blade coordinates)"]
    for k, at in enumerate(result.performance_points):
        lines.append(f"  deflection at {position_label(at)}: peak {result.peak_deflection[k]:.4g} m, RMS {result.rms_deflection[k]:.4g} m")
    for k, value in enumerate(result.peak_command):
        lines.append(f"  command u[{k}]: peak {value:.4g} {units[k]}")
    for item in result.limits:
        lines.append(f"  actuator[{item['actuator']}] {item['quantity']}: peak {item['peak']:.4g} {item['unit']}, "
                     f"limit {item['limit']:.4g} {item['unit']}{'' if item['within'] else ' EXCEEDED'}")
    lines.append(f"  blade energy amplification {result.amplification:.4g} (limit {result.growth_limit:g}); frozen "
                 f"loop at the final speed {'stable' if result.final_stable else 'UNSTABLE'}: "
                 f"{'stable' if result.stable else 'NOT STABLE'}")
    if args.out:
        lines.append(f"written to {payload['out'][0]} and {payload['out'][1]}")
    return payload, "\n".join(lines)


COMMANDS = {"modes": _cmd_modes, "sweep": _cmd_sweep, "converge": _cmd_converge, "plant": _cmd_plant, "run": _cmd_run,
            "design": _cmd_design, "analyse": _cmd_analyse, "simulate": _cmd_simulate, "init": _cmd_init}


def main(argv=None):
    """Entry point of the ``sawblade`` command; returns the exit status."""
    collected = []

    def show(message, category, filename, lineno, file=None, line=None):
        if str(message) in collected:  # said once (repeated designs in a grid repeat their warnings)
            return
        collected.append(str(message))
        print(f"warning: {message}", file=sys.stderr)

    try:
        args = _parser().parse_args(argv)
        outputs_are_not_inputs(args)
        if args.command == "init":
            payload, text = _cmd_init(args)
            _emit(args, payload, text)
            return 0
        from .study import is_campaign, load_campaign, load_study

        if args.command == "run" and is_campaign(args.file):
            _announce_campaign(args)
            study = load_campaign(args.file)
        else:
            study = load_study(args.file)
            if getattr(args, "workers", None) is not None:
                raise StudyError(f"--workers {args.workers}: {args.file} is one study; --workers sets how many "
                                 "studies of a [campaign] file run at once")
        _check_controllers(study)
        from .bounds import limit_blas_threads, usable_cores

        usable_cores()   # a bad SAWBLADE_CORES is refused now, not when a section first threads
        limiter = limit_blas_threads()
        with warnings.catch_warnings():
            warnings.simplefilter("always", SawbladeWarning)
            old = warnings.showwarning
            warnings.showwarning = show
            try:
                # dask only for --scheduler: without, pint and xarray are kept from importing it to look for it
                local = hidden("dask") if getattr(args, "scheduler", None) is None else contextlib.nullcontext()
                with limiter, local:
                    payload, text = COMMANDS[args.command](args, study)
            finally:
                warnings.showwarning = old
        if collected and isinstance(payload, dict):
            payload.setdefault("warnings", [])
            payload["warnings"] = list(dict.fromkeys(payload["warnings"] + collected))
        _emit(args, _clean(payload), text)
        return 0
    except BrokenPipeError:
        _quiet_stdout()
        return 0
    except StudyError as err:   # one line, also where a value it quotes as written holds a line break
        print(f"sawblade: error: {err}".replace("\r", "\\r").replace("\n", "\\n"), file=sys.stderr)
        return 2
    except (NumericalError, np.linalg.LinAlgError, FloatingPointError, OverflowError) as err:
        reason = " ".join(str(err).split())  # one line, also where a solver's own message has several
        print(f"sawblade: numerical failure: {reason}", file=sys.stderr)
        return 1
    except SystemExit as exc:  # --help, --version
        return int(exc.code or 0)
    except KeyboardInterrupt as exc:
        print(f"sawblade: {str(exc) or 'interrupted'}", file=sys.stderr)   # an exception is never falsy
        return 130


if __name__ == "__main__":
    sys.exit(main())
