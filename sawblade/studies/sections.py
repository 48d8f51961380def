"""Report sections of robustness studies: grids, synthesis x analysis tables, cutting-load limits."""

from __future__ import annotations

import math

import numpy as np

from ..errors import NumericalError, StudyError
from ..optional import write_netcdf
from .certified import DesignPointCertificates, certified_section, certify_grid
from .envelope import envelope_section
from .scheduled import scheduled_section
from .grids import design_all, robustness_grid, synthesis_analysis
from .output import SavedResults, save_figure
from .stages import bar_title
from .summary import parameter_title
from .trust import band_flags, band_shading, plant_statement

__all__ = ["robustness_section", "synthesis_section", "robustness_sections", "limit_section"]


def _stable_ranges(x, stable):
    """``"a to b, c to d"``: the ranges of ``x`` where ``stable`` holds."""
    parts, start = [], None
    for k, s in enumerate(stable):
        if s and start is None:
            start = k
        if start is not None and (not s or k == len(stable) - 1):
            stop = k if s else k - 1
            parts.append(f"{x[start]:g}" if start == stop else f"{x[start]:g} to {x[stop]:g}")
            start = None
    return ", ".join(parts) if parts else "nowhere"


def robustness_section(report, ds, title, out, stem, files, findings=None, certified=False, entries=None):
    """Add a robustness-grid section (figure, tables) to a report.

    ``findings`` collects each controller's stable ranges (unless ``certified``:
    the certified ranges stand in for them), smallest ``b(P, K)`` and worst
    peak gain against the open loop for the summary. ``entries``
    (:func:`sawblade.studies.certified.certify_grid`): the certified ranges,
    drawn along the figure's abscissa.
    """
    from .. import plots_robust

    sec = report.section(title)
    dims = [d for d in ds["stable"].dims if d != "controller"]
    designed = _describe_point(_design_point_of(ds))
    sec.text(f"Controllers designed at {designed} and held fixed, in closed loop "
             f"(u = -K y) with the full plant (the converged modes plus the rest of the model, as stated above) over "
             + " x ".join(f"{ds[d].attrs.get('long_name', d)} ({ds.sizes[d]} values)" for d in dims) + "."
             + (" b(P, K) is the generalised stability margin at each point (0 where the loop is unstable), of the "
                "plant from the actuator commands to the sensor outputs in their units: it changes with their "
                "scaling, and for a loop-shaping design it is not 1/gamma, the shaped plant's."
                if "stability_margin" in ds else "")
             + (" The nu-gap is measured from the design plant, in the same units; where it is below the design "
                "margin b(P0, K), stability at that point is guaranteed by the nu-gap test." if "robustly_stable" in ds
                else ""))
    x_dim = max(dims, key=lambda d: ds.sizes[d])
    bars = _certified_rows(entries or (), x_dim)
    ranges = " x ".join(f"{ds[d].attrs.get('long_name', d)} " + (
        f"{float(ds[d].min()):g} to {float(ds[d].max()):g}" if ds.sizes[d] > 2 else
        "= " + ", ".join(f"{float(v):g}" for v in ds[d].values)) + _unit_of(ds[d]) for d in dims)
    name = save_figure(files, out / f"{stem}.png",
                       plots_robust.robustness(ds, title=f"{title}\n{ranges}\ndesigned at {designed}",
                                               certified=bars))
    panels = ["closed-loop H2 norm from the (first) disturbance force to the deflection"]
    if "stability_margin" in ds:
        panels.append("b(P, K) of each controller on a log axis" + (" with the nu-gap from the design plant (black)"
                                                       if "nugap" in ds else ""))
    if "peak_gain" in ds:
        panels.append("peak gain from the disturbance to the deflection, the worst sinusoidal amplification "
                      "(grey: open loop)")
    panels.append("largest real part of the closed-loop poles (grey: open loop)")
    if bars:
        panels.append(f"where each loop's stability is certified for every {ds[x_dim].attrs.get('long_name', x_dim)}"
                      " between the samples (bars; hatched: undecided), its boundaries the exact imaginary-axis "
                      "crossings")
    sec.figure(name, "From the top: " + "; ".join(panels) + "; open loop grey and wide; each controller in its "
               "colour and marker" + ("; line styles: " + ", ".join(d for d in dims if d != x_dim)
                                      if len(dims) > 1 else "") + ".")
    others = [d for d in dims if d != x_dim]
    x = ds[x_dim].values
    rows = []
    for combo in _combinations(ds, others):
        sub = ds.sel(combo)
        for c in ds["controller"].values:
            s = sub.sel(controller=c)
            label = ", ".join(f"{k} = {v:g}" for k, v in combo.items())
            row = [str(c)] + ([label] if others else [])
            row.append(_stable_ranges(x, s["stable"].values))
            if "stability_margin" in s:
                b = s["stability_margin"].values
                row.append(float(np.min(b)))
                if "robustly_stable" in s:
                    row.append(_stable_ranges(x, s["robustly_stable"].values))
            h2 = s["h2_norm"].isel(disturbance=0).values
            finite = h2[np.isfinite(h2)]
            row.append(float(np.max(finite)) if finite.size else math.inf)
            if "peak_gain" in s:
                with np.errstate(invalid="ignore", divide="ignore"):  # unstable open or closed loop: inf
                    ratio = (s["peak_gain"].isel(disturbance=0).values
                             / sub["open_loop_peak_gain"].isel(disturbance=0).values)
                finite = ratio[np.isfinite(ratio)]
                row.append(float(20 * np.log10(np.max(finite))) if finite.size else math.inf)
            rows.append(row)
            _note_grid(findings, title, str(c), label, _in_words(findings, ds, x_dim, row[1 + bool(others)])
                       + _sampled(ds, x_dim), s, sub, certified)
        if findings is not None and not certified and "open_loop_abscissa" in sub:
            stable = _stable_ranges(x, sub["open_loop_abscissa"].values < 0)
            findings.note("open loop", "stable", f"{title}" + (f" ({label})" if others else "") + ": "
                          + _in_words(findings, ds, x_dim, stable) + _sampled(ds, x_dim))
    axis = ds[x_dim].attrs.get("long_name", x_dim)
    header = ["controller"] + (["fixed"] if others else []) + [f"stable for {axis}"]
    if "stability_margin" in ds:
        header.append("min b(P, K) (0: unstable)")
        if "robustly_stable" in ds:
            header.append(f"guaranteed by delta_nu(P0, P) < b(P0, K) for {axis}")
    header.append("max H2 norm" + (f" [{ds['h2_norm'].attrs['units']}]" if ds["h2_norm"].attrs.get("units") else "")
                  + " (stable points)")
    if "peak_gain" in ds:
        header.append("worst peak gain, closed / open loop [dB]")
    sec.table(header, rows)
    sec.files([f"{stem}.nc"])
    return sec


def _unit_of(da):
    """`` m/s``: a grid coordinate's unit with its space; ``""`` for a dimensionless one."""
    unit = da.attrs.get("units", "")
    return "" if unit in ("", "1") else f" {unit}"


def _certified_rows(entries, x_dim):
    """The certified ranges along ``x_dim`` as the robustness figure draws them: a row per loop and fixed value."""
    rows = []
    for e in entries:
        if e["parameter"] != x_dim:
            continue
        fixed = "".join(f", {k} = {v:g}" for k, v in e["at"].items())
        rows.append({"loop": e["controller"], "label": f"{e['controller']}{fixed}",
                     "stable": None if "undecided" in e else e["stable_intervals"]})
    return rows


def _sampled(ds, x_dim):
    """`` (at the 7 samples over 0 to 30000)``: the range a stable range read at the samples was looked for in."""
    x = ds[x_dim].values
    return f" (at the {x.size} samples over {float(np.min(x)):g} to {float(np.max(x)):g})"


def _in_words(findings, ds, x_dim, ranges):
    """``cutting load (load[0]) [N/m]: 0 to 30000``: ranges of a grid axis in the study's words."""
    return f"{findings.title_of(x_dim) if findings is not None else x_dim}: {ranges}"


def _note_grid(findings, title, controller, fixed, stable, s, sub, certified):
    """One controller's stable range, smallest b(P, K) and worst peak gain over one grid, for the summary."""
    if findings is None:
        return
    where = f"{title}" + (f" ({fixed})" if fixed else "")
    if not certified:
        findings.note(controller, "stable", f"{where}: {stable}")
    if "stability_margin" in s:
        findings.note(controller, "margin", f"{float(np.min(s['stability_margin'].values)):.3g} over {where}")
    if "peak_gain" in s:
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = s["peak_gain"].isel(disturbance=0).values / sub["open_loop_peak_gain"].isel(disturbance=0).values
        finite = ratio[np.isfinite(ratio)]
        if finite.size:
            findings.note(controller, "peak", f"{20 * np.log10(np.max(finite)):+.3g} dB over {where}")


def _combinations(ds, dims):
    import itertools

    for values in itertools.product(*(ds[d].values for d in dims)):
        yield {d: float(v) for d, v in zip(dims, values)}


def _design_point_of(ds):
    """The design point a robustness dataset records, ``{parameter: value}``."""
    import json

    value = ds.attrs.get("design_point", "{}")
    return json.loads(value) if isinstance(value, str) else dict(value)


def _describe_point(point):
    """``speed = 40 m/s, tension = 300 N, ...``."""
    units = {"speed": " m/s", "tension": " N"}
    return ", ".join(f"{k} = {v:g}{units.get(k, '')}" for k, v in point.items())


def synthesis_section(report, ds, title, out, stem, files):
    """Add a synthesis x analysis table (thesis tables 5.8, 5.9) to a report."""
    sec = report.section(title)
    parameter = ds.attrs.get("parameter", "parameter")
    sec.text(f"The controller {ds.attrs.get('controller')!r} designed at each {parameter} (rows) and analysed at "
             f"each {parameter} (columns): closed-loop H2 norm from the first disturbance force to the deflection, "
             "in 1e-3 m/(N s^0.5); 'unstable' where the loop is unstable.")
    analysed = ds["analysed_at"].values
    rows = []
    for d in ds["designed_at"].values:
        row = [f"{d:g}"]
        for a in analysed:
            s = ds.sel(designed_at=d, analysed_at=a)
            row.append(float(s["h2_norm"].isel(disturbance=0)) * 1e3 if bool(s["stable"]) else "unstable")
        rows.append(row)
    sec.table([f"designed at {parameter} \\ analysed at"] + [f"{a:g}" for a in analysed], rows)
    sec.files([f"{stem}.nc"])
    return sec


def robustness_sections(report, study, out, files, scheduler=None, progress=None, band=None, findings=None,
                        stages=None):
    """Design every named controller and add the ``[robustness]`` studies to a report.

    Parameters
    ----------
    report : Report
    study : Study
        With ``[robustness]`` and ``[[controller]]`` tables.
    out : pathlib.Path
        Output folder: ``robustness_K.nc`` and ``synthesis_K.nc`` (each written
        point by point and resumed after an interruption) and figures.
    files : list
        Paths written are appended.
    scheduler, progress
        As :func:`robustness_grid`.
    band, findings, stages
        The model's converged band (each design is checked against it), what
        the summary collects (:class:`sawblade.studies.summary.Findings`) and the
        stage headers (:class:`sawblade.studies.stages.Stages`).

    Returns
    -------
    dict
        ``{name: Design}`` of the controllers judged.
    """
    spec = study.robustness
    step = stages.next if stages is not None else (lambda title=None: None)
    step()
    designs = design_all(study, spec.controllers,
                         progress=bar_title(study, "controllers for the robustness studies", progress=progress))
    sec = report.section("Controllers for the robustness studies")
    sec.text("Each [[controller]] designed at the study's operating point (u = -K y) and checked on the full "
             "plant there. " + plant_statement(band))
    shaped = {name: d.details.get("shaped_margin") for name, d in designs.items()}
    rows = [[name, d.kind, int(d.order), "" if d.gamma is None else float(d.gamma), float(d.stability_margin)]
            + (["" if shaped[name] is None else shaped[name]] if any(v is not None for v in shaped.values()) else [])
            + ["stable" if d.stable else "UNSTABLE"] for name, d in designs.items()]
    sec.table(["name", "kind", "order", "gamma", "b(P0, K)"]
              + (["b(W2 Pd W1, K_inf), shaped design plant"] if any(v is not None for v in shaped.values()) else [])
              + ["loop at the design point"], rows)
    sec.text("b(P0, K) is of the full plant at the design point, from the actuator commands to the sensor outputs "
             "in their units: it changes with their scale, as the gain, phase and disk margins do not."
             + (" A loop-shaping design's own margin is that of its shaped design plant with K_inf, at least "
                "1/gamma; its weights make b(P0, K) differ from it, so a b(P0, K) far below 1/gamma does not by "
                "itself mean a fragile loop." if any(v is not None for v in shaped.values()) else ""))
    sec.files(_export_controllers(designs, out, files), "Controllers (continuous time, u = -K y)")
    for name, d in designs.items():
        band_flags(sec, findings, d.plant, d.controller, band, name)
        if findings is not None:
            findings.note(name, "margin", f"{float(d.stability_margin):.3g} at the design point")
    if any(d.kind == "envelope" for d in designs.values()):
        step()
        envelope_section(report, study, designs, out, files, findings, progress=progress)
    if any(d.kind == "scheduled" for d in designs.values()):
        step()
        scheduled_section(report, study, designs, findings)
        sec.text("A speed-scheduled controller is judged in its own section (frozen at every speed, and along "
                 "ramps); the grids, limits and tables below hold the fixed controllers only.")
    controllers = {name: d.controller for name, d in designs.items() if d.kind != "scheduled"}
    certificates = None
    if spec.certify:   # the design point's certificates, shared by the grids and the limits over one parameter
        certificates = DesignPointCertificates(study.model())
        for item in spec.limits:
            certificates.plan(item.over, (item.lower, item.upper))
    for k, grid_spec in enumerate(spec.grids):
        step()
        stem = f"robustness_{k}"
        saved = SavedResults()
        ds = robustness_grid(study, controllers, grid_spec.grid(), path=out / f"{stem}.nc", scheduler=scheduler,
                             progress=progress, margin=spec.margin, nugap=spec.nugap, peak=spec.peak_gain,
                             settings={name: d.settings for name, d in designs.items()},
                             description=grid_spec.title, log=saved)
        files.append(out / f"{stem}.nc")
        entries = None
        if spec.certify:    # certified first: the grid's figure draws the certified ranges
            step()
            entries = certify_grid(study, controllers, grid_spec, certificates,
                                   progress=bar_title(study, f"{grid_spec.title}: certified stability",
                                                      progress=progress))
        saved.state(robustness_section(report, ds, grid_spec.title, out, stem, files, findings,
                                       certified=spec.certify, entries=entries), f"{stem}.nc")
        if spec.certify:
            certified_section(report, entries, grid_spec.title, out, f"certified_{k}", files, findings)
    for k, item in enumerate(spec.limits):
        step()
        limit_section(report, study, controllers, item, out, f"limit_{k}", files, findings, certify=spec.certify,
                      progress=progress, certificates=certificates, band=band)
    for k, item in enumerate(spec.synthesis):
        step()
        stem = f"synthesis_{k}"
        saved = SavedResults()
        ds = synthesis_analysis(study, item.controller, item.over, item.values, path=out / f"{stem}.nc",
                                scheduler=scheduler, progress=progress, log=saved)
        files.append(out / f"{stem}.nc")
        saved.state(synthesis_section(report, ds, item.title, out, stem, files), f"{stem}.nc")
    return designs


def _export_controllers(designs, out, files):
    """``K_<name>.json`` for every design (continuous time, with its Tustin form if asked); the file names."""
    from ..control.discrete import export_json
    from ..study.controllers import controller_file

    names = []
    for name, d in designs.items():
        path = out / controller_file(name)
        export_json(d.controller, path, d.kind, d.settings)
        files.append(path)
        names.append(path.name)
    return names


def _locus_crossing(x, abscissa, margin):
    """First crossing of ``abscissa + margin`` through zero along ``x``, linearly interpolated (``inf``: none)."""
    g = np.asarray(abscissa, dtype=float) + margin
    above = np.flatnonzero(g > 0.0)
    if above.size == 0:
        return math.inf
    k = int(above[0])
    if k == 0:
        return float(x[0])
    return float(x[k - 1] + (x[k] - x[k - 1]) * (-g[k - 1]) / (g[k] - g[k - 1]))


def limit_section(report, study, controllers, spec, out, stem, files, findings=None, certify=False, progress=None,
                  certificates=None, band=None):
    """The largest stable value of a load, open loop and with each controller (thesis 5.8).

    Each limit is found by :func:`sawblade.limits.stability_limit` (a scan
    for the first crossing, then the bracket narrowed on the spectral abscissa) and
    checked against the crossing of a root locus on an even grid (linear
    interpolation: they agree to within one grid step); H2 norms of the
    deflection and the mean vibration energy over the same range come from
    :func:`sawblade.closedloop.h2.h2_curves`; the loops are computed at once
    (:func:`sawblade.closedloop.limits.loop_limits`), with progress bars
    unless ``progress`` is False. With ``certify`` the whole range is also
    certified (:func:`sawblade.closedloop.certify.certify_stability`: every
    value, not only samples), a third route to the limit; ``certificates``
    (:class:`sawblade.studies.certified.DesignPointCertificates`) keeps them
    for, or takes them from, the grids' certified sections.
    """
    from .. import plots_robust
    from ..closedloop.certify import certify_stability
    from ..closedloop.limits import loop_limits
    from .certified import stable_ranges_text

    model = study.model()
    if not model.is_affine(spec.over):
        raise StudyError(f"{study.source}: [[robustness.limit]] over {spec.over!r}: needs a parameter that enters "
                         "the model affinely (a load value, speed, tension, eta, xi)")
    disturbances = [d.at for d in study.disturbances] or None
    loops = {"open loop": None}
    loops.update(controllers)
    sec = report.section(spec.title)
    title = parameter_title(study, spec.over)
    sec.text(f"The largest {title} in [{spec.lower:g}, {spec.upper:g}] {study.parameter_units(spec.over)} "
             "at which the blade stays stable, open loop and with each controller held fixed (u = -K y): a scan "
             f"of {spec.samples} points brackets the first loss of stability, then the ITP method (regula falsi "
             "held within one step of bisection's count) on the closed-loop spectral abscissa narrows it to a "
             f"relative {spec.tolerance:g} (the table shows its unstable end, the note its stable end)"
             + (f", with a decay rate of at least {spec.margin:g} 1/s required" if spec.margin else "")
             + ". The root locus on an even grid is the independent check"
             + ("; the certificate (guardian map) decides stability for every value of the range." if certify
                else "."))
    rows, loci, curves, limits, data = [], {}, {}, {}, {}
    values = np.linspace(spec.lower, spec.upper, spec.locus) if spec.locus else None
    bars = bar_title(study, spec.title, progress=progress)
    found = loop_limits(model, spec.over, loops, spec.upper, lower=spec.lower, tolerance=spec.tolerance,
                        samples=spec.samples, margin=spec.margin, values=values, disturbances=disturbances,
                        progress=bars)
    refined = _refined_limits(sec, findings, study, spec, model, loops, found, title, bars)
    open_limit = None
    for name, K in loops.items():
        lim, locus, curve = found[name]
        limits[name] = lim.limit
        if open_limit is None:
            open_limit = lim.limit
        row = [name, lim.limit if math.isfinite(lim.limit) else "stable over the range", lim.kind or "",
               "" if lim.frequency_hz is None else float(lim.frequency_hz),
               (lim.limit / open_limit) if math.isfinite(lim.limit) and math.isfinite(open_limit) and open_limit else ""]
        if refined is not None:
            row += _refined_cells(refined[name])
        if values is not None:
            loci[name] = locus
            crossing = _locus_crossing(values, locus["spectral_abscissa"].values, spec.margin)
            step = values[1] - values[0]
            row += [crossing if math.isfinite(crossing) else "none",
                    abs(crossing - lim.limit) / step if math.isfinite(crossing) and math.isfinite(lim.limit) else ""]
            curves[name] = curve
            data[name] = curves[name]
        if certify:
            try:
                cert = (certificates.certify(name, K, spec.over, (spec.lower, spec.upper)) if certificates is not None
                        else certify_stability(model, K, spec.over, (spec.lower, spec.upper)))
                ranges = stable_ranges_text(cert.stable_intervals)
            except (StudyError, NumericalError) as error:
                ranges = f"undecided ({error})"
            row.append(ranges)
            if findings is not None:
                findings.note(name, "stable", f"{title}: {ranges} (certified over {spec.lower:g} to {spec.upper:g})")
        rows.append(row + [lim.note])
        if findings is not None:
            findings.note(name, "limit", _limit_text(study, spec, lim.limit))
    header = ["loop", f"largest stable {title}", "instability", "frequency [Hz]", "ratio to open loop"]
    if refined is not None:
        header += ["on the refined model", "change [%]", "converged"]
    if values is not None:
        header += ["root-locus crossing", "difference / locus step"]
    if certify:
        header.append(f"certified stable for {title} in [{spec.lower:g}, {spec.upper:g}]")
    sec.table(header + ["note"], rows)
    if loci:
        band_hz, shaded = band_shading(band, max(float(np.nanmax(locus["frequency_hz"].values))
                                                 for locus in loci.values()))
        name = save_figure(files, out / f"{stem}.png",
                           plots_robust.stability_limits(loci, curves, limits, title=spec.title, band_hz=band_hz))
        sec.figure(name, f"Root loci (frequency against growth rate{shaded}) and the spectral abscissa against the "
                         f"{title}, open loop (dark grey) and with each controller; below: the H2 norm from the "
                         "(first) disturbance force to the deflection at the sensors and the mean blade energy under "
                         "a white disturbance force of unit intensity. Dotted, in each loop's colour: its largest "
                         "stable value (the unstable end of the narrowed bracket, as in the table).")
        import xarray as xr

        ds = xr.concat([curves[n].expand_dims(loop=[n]) for n in curves], dim="loop")
        ds["limit"] = (("loop",), np.array([limits[n] for n in curves]))
        ds.attrs.update(study=str(study.source), feedback="u = -K y", parameter=spec.over)
        write_netcdf(ds, out / f"{stem}.nc")
        files.append(out / f"{stem}.nc")
        sec.files([f"{stem}.nc"])
        energy_rows = []
        for n, c in curves.items():
            e = c["mean_energy"].isel(disturbance=0).values
            energy_rows.append([n, float(e[0]), float(e[len(e) // 2]) if np.isfinite(e[len(e) // 2]) else "unstable"])
        sec.table(["loop", f"mean energy at {title} = {values[0]:g} [J/(N^2 s)]",
                   f"at {values[len(values) // 2]:g}"], energy_rows,
                  caption="vibration energy with and without control")
    return sec


def _refined_limits(sec, findings, study, spec, model, loops, found, title, bars):
    """Each loop's limit on the model refined everywhere, said in ``sec`` and flagged where it moves (or None)."""
    from ..closedloop.limit_convergence import LIMIT_CONVERGENCE, refined_limits

    if not spec.convergence:
        sec.text("The limits are not checked against a refined model (convergence = false in the study): how far "
                 "they have converged in the number of terms is not known here.")
        return None
    refined = refined_limits(model, spec.over, {name: (K, found[name][0].limit) for name, K in loops.items()},
                             spec.lower, spec.upper, spec.tolerance, spec.margin, progress=bars)
    first = next((r for r in refined.values() if r is not None), None)
    if first is None:
        return refined
    sec.text(f"Each limit is also found on the model refined everywhere ({first.terms_text} terms, the model the "
             f"error estimate compares with), with the same controller: a limit that moves by {LIMIT_CONVERGENCE:.0%} "
             "or more there has not converged in the number of terms, and is flagged.")
    units = study.parameter_units(spec.over)
    for name, r in refined.items():
        if r is not None and not r.converged:
            text = (f"{name}: the largest stable {title} is {r.limit:.6g} {units} on the model but "
                    f"{r.text(units)}: not converged in the number of terms")
            sec.text("Warning: " + text + "; raise [discretisation] terms until it settles.", "warning")
            if findings is not None:
                findings.flag(text, loop=None if name == "open loop" else name)
    return refined


def _refined_cells(r):
    """The refined-model cells of a loop's row: value, change [%], converged."""
    if r is None:
        return ["", "", ""]
    value = r.refined if math.isfinite(r.refined) else ("stable over the range" if r.refined > 0 else "not found")
    return [value, 100.0 * r.change if math.isfinite(r.change) else "", "yes" if r.converged else "NO"]


def _limit_text(study, spec, limit):
    """``largest stable cutting load (load[0]): 37.9 kN/m``-like, in SI."""
    value = f"{limit:.6g} {study.parameter_units(spec.over)}" if math.isfinite(limit) else \
        f"stable up to {spec.upper:g} (the range searched)"
    return f"largest stable {parameter_title(study, spec.over)}: {value}"
