"""Figures: Campbell diagrams, mode shapes, convergence and Bode plots (stress fields: :mod:`sawblade.plots_stress`;
robustness grids, limits and envelope designs: :mod:`sawblade.plots_robust`).

Computing lives elsewhere; these functions only draw what they are given and
return the matplotlib ``Figure``. matplotlib is imported when a function is
called, never when sawblade is imported.
"""

from __future__ import annotations

import functools
import math
import sys
from pathlib import Path

import numpy as np

from .files import replacing

__all__ = ["pyplot", "campbell", "mode_shapes", "plate_mode_shapes", "travelling_wave", "convergence_plot", "bode", "save",
           "disturbance_response", "time_histories", "noise_sensitivity", "singular_value_plot", "ramp_response",
           "shade_beyond_band", "finish", "ERROR_FLOOR", "axis_label", "legend_beside", "line_style", "MARKERS", "DASHES"]


def pyplot():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg") and not hasattr(sys, "ps1"):  # not interactive
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def finish(fig):
    """``fig``, ready to be drawn: log axes labelled in plain text, the tight layout made once.

    matplotlib labels log and symlog ticks in mathtext (``$10^{2}$``), slow to
    parse; here they are plain numbers (``0.01``, ``20``, ``1000``) where the
    axis lies within 1e-3 to 1e5, else powers in Unicode (``10⁻⁶``, ``2×10⁻⁶``),
    on the ticks matplotlib labels. No layout engine is left on the figure, so
    that ``savefig`` draws it once.
    """
    from matplotlib.ticker import LogFormatterMathtext

    plain = _plain_log_formatter()
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            for ticks, put in ((axis.major, axis.set_major_formatter), (axis.minor, axis.set_minor_formatter)):
                if isinstance(ticks.formatter, LogFormatterMathtext):   # matplotlib's default on a log axis
                    put(plain(ticks.formatter._base, ticks.formatter.labelOnlyBase))
    fig.tight_layout()
    fig.set_layout_engine(None)     # tight_layout leaves a placeholder, for which savefig draws twice
    return fig


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


@functools.cache
def _plain_log_formatter():
    """The class of :func:`finish`'s log tick labels (made on first use: matplotlib is imported late)."""
    from matplotlib.ticker import LogFormatter

    class PlainLogFormatter(LogFormatter):
        def __call__(self, x, pos=None):
            if x == 0 or not super().__call__(x, pos):      # matplotlib's choice of the ticks labelled
                return "0" if x == 0 else ""
            view = [abs(v) for v in self.axis.get_view_interval()]
            low = min([v for v in view if v > 0] + [getattr(self.axis.get_transform(), "linthresh", math.inf)])
            if 1e-3 <= low and max(view) <= 1e5:
                return self.fix_minus(f"{x:g}")
            exponent = math.floor(math.log(abs(x), self._base) + 1e-9)
            coeff = abs(x) / self._base ** exponent
            power = f"{self._base:g}" + str(exponent).translate(_SUPERSCRIPT)
            return self.fix_minus(("-" if x < 0 else "") + ("" if math.isclose(coeff, 1.0) else f"{coeff:.3g}×")
                                  + power)

    return PlainLogFormatter


def axis_label(da):
    """``band speed [m/s]``: a data array's long name and unit, as axes are labelled."""
    units = da.attrs.get("units", "")
    name = da.attrs.get("long_name", da.name)
    return f"{name} [{units}]" if units and units != "1" else str(name)


def campbell(dataset, hz=True, title=None, band_hz=None):
    """Frequency and growth rate against the swept parameter.

    Parameters
    ----------
    dataset : xarray.Dataset
        A sweep (:func:`sawblade.sweep.modes_dataset`).
    hz : bool
        Frequencies in Hz (else rad/s).
    title : str, optional
        Figure title.
    band_hz : float, optional
        The model's converged band [Hz]: above it the upper axes are shaded
        grey (:func:`shade_beyond_band`; with ``hz`` only).

    Returns
    -------
    matplotlib.figure.Figure
        Upper axes: frequency of each tracked mode; lower: growth rate (on a
        symmetric log axis, linear within :data:`GROWTH_LINTHRESH` of zero,
        where some mode is unstable). Values of the parameter where a mode
        diverges or flutters are shaded red.
    """
    plt = pyplot()
    name = dataset.attrs["parameter"]
    x = dataset[name]
    freq = dataset["frequency_hz" if hz else "frequency"]
    grow = dataset["growth_rate"]
    unstable = (dataset["instability"] > 0).any("mode").values
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(8, 6), gridspec_kw={"height_ratios": [2, 1]})
    for k, mode in enumerate(dataset["mode"].values):
        style = line_style(k, x.size)
        top.plot(x, freq.sel(mode=mode), lw=1.4, label=f"mode {mode}", **style)
        bottom.plot(x, grow.sel(mode=mode), lw=1.2, **style)
    for ax in (top, bottom):
        _shade(ax, x.values, unstable)
        ax.grid(True, alpha=0.3)
    top.set_ylabel(axis_label(freq))
    bottom.set_ylabel(axis_label(grow))
    bottom.set_xlabel(axis_label(x))
    bottom.axhline(0.0, color="k", lw=0.6)
    if unstable.any():      # a slow flutter (0.01 1/s) beside fast decay (-15 1/s) stays visible
        bottom.set_yscale("symlog", linthresh=GROWTH_LINTHRESH)
    shade_beyond_band((top,), band_hz if hz else None, axis="y")
    legend_beside(top)
    if title:
        top.set_title(title, fontsize="medium", wrap=True)
    return finish(fig)


#: Where a Campbell diagram has an unstable range, its growth rates are on a symmetric log axis, linear
#: within this [1/s] of zero.
GROWTH_LINTHRESH = 0.01

MARKERS = "os^vDx*+"
DASHES = ("-", "--", "-.", ":")


def line_style(k, points):
    """Mode ``k``'s colour, dashes and markers (every tenth point): the modes told apart in grey-scale print too."""
    return {"color": f"C{k % 10}", "ls": DASHES[k % len(DASHES)], "marker": MARKERS[k % len(MARKERS)],
            "ms": 3.5, "markevery": max(1, points // 10)}


def _shade(ax, x, mask):
    if not mask.any():
        return
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.astype(int), [0]))))
    for start, stop in zip(edges[::2], edges[1::2]):
        lo = x[start]
        hi = x[min(stop, x.size - 1)]
        ax.axvspan(lo, hi, color="tab:red", alpha=0.12, lw=0)


def _beyond_band_title(ax, text, above):
    """A mode's panel title; above the converged band: grey shading, the title saying so (``gid`` BEYOND_BAND)."""
    if above:
        ax.set_title(text + ": above the converged band", fontsize="small", color="0.35")
        ax.title.set_gid(BEYOND_BAND)
    else:
        ax.set_title(text, fontsize="small")


def mode_shapes(modes, span, count=4, points=201, title=None, band_hz=None):
    """Real and imaginary parts of complex mode shapes along the span.

    Parameters
    ----------
    modes : Modes
        Eigenmodes (with shape functions).
    span : float
        Length l [m].
    count : int
        Number of modes drawn.
    points : int
        Points along the span.
    title : str, optional
        Figure title.
    band_hz : float, optional
        The model's converged band [Hz]: a mode above it is shaded grey and
        its title says so.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = pyplot()
    count = min(count, len(modes))
    x = np.linspace(0.0, span, points)
    w = modes.shapes(x)
    fig, axes = plt.subplots(count, 1, sharex=True, figsize=(8.5, 1.7 * count + 0.8), squeeze=False)
    for k, ax in enumerate(axes[:, 0]):
        ax.plot(x, w[:, k].real, label="real part")
        ax.plot(x, w[:, k].imag, "--", label="imaginary part")
        f = modes.frequencies_hz[k]
        s = modes.growth_rates[k]
        ax.set_ylabel(f"mode {k + 1}\nw / max|w|")
        above = band_hz is not None and f > band_hz
        if above:
            ax.axvspan(0.0, span, color="0.55", alpha=0.18, lw=0, gid=BEYOND_BAND)
        _beyond_band_title(ax, f"mode {k + 1}: {f:.2f} Hz, growth rate {s:.3g} 1/s", above)
        ax.axhline(0, color="k", lw=0.5)
        ax.grid(True, alpha=0.3)
    legend_beside(axes[0, 0])
    axes[-1, 0].set_xlabel("position along the span x [m]")
    if title:
        fig.suptitle(title, fontsize="medium", wrap=True)
    return finish(fig)


def travelling_wave(modes, span, mode=0, steps=12, points=201, edge_y=None, title=None):
    """Snapshots of one complex mode over a period: the wave travels against the band.

    Parameters
    ----------
    edge_y : float, optional
        For a plate: the line ``y = edge_y`` [m] along which the motion is drawn.
    title : str, optional
        What is drawn where (the study, its operating point); the mode and its
        frequency follow.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = pyplot()
    x = np.linspace(0.0, span, points)
    where = x if edge_y is None else np.column_stack([x, np.full_like(x, edge_y)])
    t, w = modes.motion(where, mode=mode, steps=steps)
    fig, ax = plt.subplots(figsize=(7, 3))
    colours = plt.cm.viridis(np.linspace(0, 1, steps))
    for k in range(steps):
        ax.plot(x, w[k], color=colours[k], lw=1)
    ax.set_xlabel("position along the span x [m]" + ("" if edge_y is None else f" (at y = {edge_y:g} m)"))
    ax.set_ylabel("w / max|w|")
    what = f"mode {mode + 1} over one period ({modes.frequencies_hz[mode]:.2f} Hz), dark to light"
    ax.set_title(what if title is None else f"{title}\n{what}", fontsize="small", wrap=True)
    ax.grid(True, alpha=0.3)
    return finish(fig)


def plate_mode_shapes(modes, span, width, count=4, nx=81, ny=25, title=None, band_hz=None):
    """Contour plots of complex plate modes: real part, imaginary part, nodal lines.

    Parameters
    ----------
    modes : Modes
        Eigenmodes of a plate model (shape functions of ``(x, y)`` points).
    span, width : float
        Plate size l, b [m].
    count : int
        Number of modes (rows).
    band_hz : float, optional
        The model's converged band [Hz]: a mode above it is titled so (grey).

    Returns
    -------
    matplotlib.figure.Figure
        For each mode, the real and the imaginary parts (90 degrees apart in
        time) with their zero contours (nodal lines) in black; one colour bar,
        ``w / max|w|``.
    """
    plt = pyplot()
    count = min(count, len(modes))
    x, y = np.linspace(0.0, span, nx), np.linspace(0.0, width, ny)
    gx, gy = np.meshgrid(x, y, indexing="ij")
    w = modes.shapes(np.column_stack([gx.ravel(), gy.ravel()]))
    aspect = max(width / span, 0.12)
    fig, axes = plt.subplots(count, 2, figsize=(9.5, (0.7 + 3.8 * aspect) * count + 0.9), squeeze=False,
                             sharex=True, sharey=True)
    levels = np.linspace(-1.0, 1.0, 21)
    for k in range(count):
        shape = w[:, k].reshape(gx.shape)
        f = modes.frequencies_hz[k]
        for j, (part, label) in enumerate(((shape.real, "real"), (shape.imag, "imaginary"))):
            ax = axes[k, j]
            filled = ax.contourf(gx, gy, np.clip(part, -1, 1), levels=levels, cmap="RdBu_r")
            if np.ptp(part) > 1e-6:
                ax.contour(gx, gy, part, levels=[0.0], colors="k", linewidths=0.8)
            ax.set_aspect("equal")
            _beyond_band_title(ax, f"mode {k + 1}, {label} part ({f:.2f} Hz)", band_hz is not None and f > band_hz)
    for ax in axes[-1]:
        ax.set_xlabel("x along the span [m]")
    for ax in axes[:, 0]:
        ax.set_ylabel("y across [m]")
    if title:
        fig.suptitle(title, fontsize="medium", wrap=True)
    finish(fig)
    fig.subplots_adjust(right=0.87)     # room for the colour bar, its ticks and label inside the figure
    bar = fig.colorbar(filled, cax=fig.add_axes([0.895, 0.25, 0.018, 0.5]), ticks=[-1, -0.5, 0, 0.5, 1])
    bar.set_label("w / max|w|")
    return fig


def convergence_plot(dataset, title=None, tolerance=None, rounding=None):
    """Relative eigenvalue error against the number of terms, per basis (dashes) and mode (colour and marker).

    Parameters
    ----------
    dataset : xarray.Dataset
        From :func:`sawblade.convergence.convergence`.
    title : str, optional
        Figure title (default: the reference model).
    tolerance : float, optional
        The band tolerance: a mode whose error lies below it counts as
        converged; drawn as a dotted line.
    rounding : float, optional
        Errors below it are the eigen-solver's rounding, not the
        discretisation's: shaded (``gid`` :data:`ROUNDING`). Errors of 0 (or
        below :data:`ERROR_FLOOR`) are drawn at it with open markers.
    """
    from matplotlib.lines import Line2D

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8.5, 4.5))
    err = dataset["relative_error"]
    floor = ERROR_FLOOR
    bases = [str(b) for b in dataset["basis"].values]
    dashes = {basis: DASHES[j % len(DASHES)] for j, basis in enumerate(bases)}
    clipped = False
    for basis in bases:
        for k, mode in enumerate(dataset["mode"].values):
            raw = err.sel(basis=basis, mode=mode).values
            style = {"color": f"C{k % 10}", "marker": MARKERS[k % len(MARKERS)], "ms": 3.5}
            ax.loglog(dataset["terms"], np.maximum(raw, floor), ls=dashes[basis], lw=1.1, **style)
            low = raw < floor
            if low.any():
                clipped = True
                ax.loglog(dataset["terms"].values[low], np.full(low.sum(), floor), ls="none", mfc="white", **style)
    handles = [Line2D([], [], color=f"C{k % 10}", marker=MARKERS[k % len(MARKERS)], ms=3.5, ls="none",
                      label=f"mode {mode}") for k, mode in enumerate(dataset["mode"].values)]
    handles += [Line2D([], [], color="0.3", ls=dashes[basis], label=f"{basis} basis") for basis in bases]
    if clipped:
        handles.append(Line2D([], [], color="0.3", marker="o", mfc="white", ls="none", ms=3.5,
                              label=f"0 or below {floor:g}: drawn at {floor:g}"))
    if tolerance is not None:
        handles.append(ax.axhline(tolerance, color="k", ls=":", lw=1.0, gid=BAND_TOLERANCE,
                                  label=f"band tolerance {tolerance:g} (converged below)"))
    if rounding is not None:
        low, high = ax.get_ylim()
        handles.append(ax.axhspan(min(low, floor), rounding, color="0.55", alpha=0.18, lw=0, gid=ROUNDING,
                                  label=f"below {rounding:.2g}: rounding"))
        ax.set_ylim(min(low, floor), high)
    ax.set_xlabel(axis_label(dataset["terms"]))
    ax.set_ylabel(axis_label(err))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(handles=handles, fontsize="x-small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title(title or f"against the {dataset.attrs.get('reference_basis')} "
                          f"basis with {dataset.attrs.get('reference_terms')} terms", fontsize="small", wrap=True)
    return finish(fig)


def bode(omega, response, labels=None, title=None, overlays=None, band_hz=None):
    """Bode plot of frequency responses.

    Parameters
    ----------
    omega : ndarray
        Angular frequencies [rad/s]; plotted in Hz.
    response : ndarray, shape (len(omega),) or (len(omega), curves)
        Complex responses.
    labels : sequence of str, optional
        One per curve.
    overlays : sequence of (omega, response, label, style), optional
        More curves on their own frequencies (a measurement, a fitted model).
    band_hz : float, optional
        The model's converged band [Hz]: the frequencies above are shaded
        (:func:`shade_beyond_band`).
    """
    plt = pyplot()
    H = np.asarray(response)
    if H.ndim == 1:
        H = H[:, None]
    f = np.asarray(omega) / (2 * np.pi)
    fig, (mag, ph) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    for k in range(H.shape[1]):
        label = labels[k] if labels else None
        mag.semilogx(f, 20 * np.log10(np.maximum(np.abs(H[:, k]), 1e-300)), label=label)
        ph.semilogx(f, np.degrees(np.unwrap(np.angle(H[:, k]))))
    for w, Hm, label, style in overlays or ():
        fm, Hm = np.asarray(w) / (2 * np.pi), np.asarray(Hm)
        mag.semilogx(fm, 20 * np.log10(np.maximum(np.abs(Hm), 1e-300)), style, ms=3, label=label)
        ph.semilogx(fm, np.degrees(np.unwrap(np.angle(Hm))), style, ms=3)
    labels = labels or [lab for _, _, lab, _ in overlays or ()]
    shade_beyond_band((mag, ph), band_hz)
    mag.set_ylabel("magnitude [dB]")
    ph.set_ylabel("phase [deg]")
    ph.set_xlabel("frequency [Hz]")
    for ax in (mag, ph):
        ax.grid(True, which="both", alpha=0.3)
    if labels or band_hz is not None:
        _legend(mag, fontsize="small")
    if title:
        mag.set_title(title)
    return finish(fig)


def _db(gain):
    return 20 * np.log10(np.maximum(np.abs(gain), 1e-300))


def _columns(values):
    values = np.asarray(values)
    return values[:, None] if values.ndim == 1 else values


def disturbance_response(omega, open_gain, closed_gain, labels=None, resonances=None,
                         ylabel="deflection / force [dB re 1 m/N]", title=None, band_hz=None):
    """Open-loop (dashed) and closed-loop (solid) gains against frequency.

    Parameters
    ----------
    omega : ndarray
        Angular frequencies [rad/s]; plotted in Hz.
    open_gain, closed_gain : ndarray, shape (len(omega),) or (len(omega), curves)
        Gains (complex responses or magnitudes), one column per channel.
    labels : sequence of str, optional
        One per channel.
    resonances : ndarray, optional
        Open-loop resonance frequencies [rad/s], marked by dotted lines.
    band_hz : float, optional
        The model's converged band [Hz]; above it shaded.
    """
    plt = pyplot()
    f = np.asarray(omega) / (2 * np.pi)
    Go, Gc = _columns(open_gain), _columns(closed_gain)
    fig, ax = plt.subplots(figsize=(7, 4))
    for k in range(Go.shape[1]):
        name = f" ({labels[k]})" if labels else ""
        line, = ax.semilogx(f, _db(Go[:, k]), "--", lw=0.9, label="open loop" + name)
        ax.semilogx(f, _db(Gc[:, k]), "-", lw=1.1, color=line.get_color(), label="closed loop" + name)
    for w in np.atleast_1d(resonances if resonances is not None else []):
        ax.axvline(w / (2 * np.pi), color="0.6", lw=0.6, ls=":")
    shade_beyond_band((ax,), band_hz)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(ylabel)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")
    if title:
        ax.set_title(title)
    return finish(fig)


def _loop_style(label, k):
    """Open loop grey, wide and faint; closed loop in colour, thin: told apart without colour too."""
    if str(label).startswith("open loop"):
        return {"lw": 1.6, "color": "0.45", "alpha": 0.55, "label": label}
    return {"lw": 0.7, "color": f"C{k}", "label": label}


def _level_style(label, k):
    """Dashed levels in the colour of their loop; a limit (label ``limit: ...``) red and dotted."""
    if str(label).startswith("limit"):
        return {"color": "tab:red", "lw": 1.0, "ls": ":"}
    return {"color": "0.3" if str(label).startswith("open") else f"C{k}", "lw": 0.9, "ls": "--"}


def time_histories(panels, title=None):
    """Stacked time histories sharing the time axis, each legend beside its axes (never over the data).

    Parameters
    ----------
    panels : sequence of dict
        One per axes: ``ylabel``, ``curves`` (``(t [s], values, label)``
        triples; an ``open loop...`` curve grey, wide and faint) and optionally
        ``levels`` (``(value, label)`` pairs drawn as dashed lines at
        ``+-value``, e.g. RMS values, the k-th in the colour of the k-th curve;
        labels starting with ``limit`` red and dotted), ``flags`` (sentences,
        e.g. a response beyond a limit of the linear model, each a red legend
        entry marked ``!`` whose handle's ``gid`` is :data:`BEYOND_LIMIT`) and
        ``xlim`` ((start, stop) [s]).
    """
    plt = pyplot()
    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(8.5, 1.2 + 2.1 * len(panels)), squeeze=False)
    for ax, panel in zip(axes[:, 0], panels):
        for k, (t, y, label) in enumerate(panel["curves"]):
            ax.plot(t, y, **_loop_style(label, k))
        for k, (value, label) in enumerate(panel.get("levels", ())):
            style = _level_style(label, k)
            ax.axhline(value, **style, label=label)
            ax.axhline(-value, **style)
        ax.set_ylabel(panel["ylabel"])
        ax.grid(True, alpha=0.3)
        _flagged_legend(ax, panel.get("flags", ()))
        if "xlim" in panel:
            ax.set_xlim(*panel["xlim"])
    axes[-1, 0].set_xlabel("time [s]")
    if title:
        axes[0, 0].set_title(title)
    return finish(fig)


def ramp_response(datasets, labels=None, title=None, point=0, modes=None, command=True, flags=(), band_hz=None):
    """A speed ramp against time: deflection, command, speed and the frozen loop's frequencies.

    Parameters
    ----------
    datasets : xarray.Dataset or sequence of them
        Ramp simulations (:meth:`sawblade.closedloop.ramp.RampResponse.dataset`),
        drawn over each other (e.g. open and closed loop).
    labels : sequence of str, optional
        One per dataset (default their ``loop`` attribute).
    point : int
        The performance point whose deflection is drawn.
    modes : int, optional
        How many of the frozen loop's lightly damped poles to draw (default all recorded).
    command : bool
        Draw the actuator command (when a dataset has a controller).
    flags : sequence of str
        Sentences naming the responses beyond a limit of the linear model, each a
        red legend entry marked ``!`` beside the deflection (handle ``gid``
        :data:`BEYOND_LIMIT`), as in :func:`time_histories`.
    band_hz : float, optional
        The model's converged band [Hz]: the frozen modes' frequencies above
        it are shaded grey (:func:`shade_beyond_band`).

    Returns
    -------
    matplotlib.figure.Figure
        Deflection [m]; actuator command (with ``command``, when a dataset has a controller);
        speed [m/s]; frequencies of the frozen loop's lightly damped poles [Hz]
        at the instantaneous speed. Legends beside the axes, never over the curves.
    """
    plt = pyplot()
    sets = [datasets] if hasattr(datasets, "data_vars") else list(datasets)
    names = list(labels) if labels is not None else [str(ds.attrs.get("loop", k)) for k, ds in enumerate(sets)]
    closed = [k for k, ds in enumerate(sets) if ds.attrs.get("loop") != "open"] if command else []
    rows = 4 if closed else 3
    fig, axes = plt.subplots(rows, 1, sharex=True, figsize=(8.5, 1.4 + 2.0 * rows))
    for k, ds in enumerate(sets):
        axes[0].plot(ds["time"], ds["deflection"].isel(point=point), **_loop_style(names[k], k))
    x = float(sets[0]["point_x"].values[point])
    axes[0].set_ylabel(f"deflection at x = {x:g} m [m]")
    if closed:
        for k in closed:
            ds = sets[k]
            axes[1].plot(ds["time"], ds["command"].isel(actuator=0), lw=0.6, color=f"C{k}", label=names[k])
        axes[1].set_ylabel(f"command [{sets[closed[0]]['command'].attrs.get('units', '')}]")
    ax_speed, ax_freq = axes[-2], axes[-1]
    ax_speed.plot(sets[0]["time"], sets[0]["speed"], color="k", lw=1.0)
    ax_speed.set_ylabel(axis_label(sets[0]["speed"]))
    for k, ds in enumerate(sets):
        f = ds["frozen_frequency"] / (2 * np.pi)
        count = f.sizes["mode"] if modes is None else min(int(modes), f.sizes["mode"])
        for m in range(count):
            ax_freq.plot(ds["frozen_time"], f.isel(mode=m), lw=0.9, color=f"C{k}", ls="-" if k == 0 else "--",
                         label=names[k] if m == 0 else None)
    ax_freq.set_ylabel("frozen modes [Hz]")
    shade_beyond_band([ax_freq], band_hz, axis="y")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    for ax in (axes[0], ax_freq) + ((axes[1],) if closed else ()):
        _flagged_legend(ax, flags if ax is axes[0] else ())
    axes[-1].set_xlabel("time [s]")
    if title:
        axes[0].set_title(title)
    return finish(fig)


def noise_sensitivity(omega, to_command, to_deflection, controller=None, labels=None, title=None, band_hz=None):
    """Closed-loop gains from sensor noise to the commands (``|K S|``) and to the deflections (``|T|``-like).

    Parameters
    ----------
    omega : ndarray
        Angular frequencies [rad/s]; plotted in Hz.
    to_command, to_deflection : ndarray, shape (len(omega),) or (len(omega), curves)
        Gains (largest singular values for several channels).
    controller : ndarray, optional
        ``|K|`` (or its largest singular value), drawn dotted for reference.
    labels : sequence of str, optional
        Names of the designs (one per column).
    band_hz : float, optional
        The model's converged band [Hz]; above it shaded.
    """
    plt = pyplot()
    f = np.asarray(omega) / (2 * np.pi)
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    Gu, Gz = _columns(to_command), _columns(to_deflection)
    for k in range(Gu.shape[1]):
        label = labels[k] if labels else None
        top.semilogx(f, _db(Gu[:, k]), lw=1.1, color=f"C{k}", label=label)
        bottom.semilogx(f, _db(Gz[:, k]), lw=1.1, color=f"C{k}", label=label)
    if controller is not None:
        top.semilogx(f, _db(_columns(controller)[:, 0]), ":", color="k", lw=0.9, label="|K|")
    shade_beyond_band((top, bottom), band_hz)
    top.set_ylabel("noise to command [dB]")
    bottom.set_ylabel("noise to deflection [dB]")
    bottom.set_xlabel("frequency [Hz]")
    for ax in (top, bottom):
        ax.grid(True, which="both", alpha=0.3)
    if labels or controller is not None:
        top.legend(fontsize="small")
    if title:
        top.set_title(title)
    return finish(fig)


def singular_value_plot(omega, sigmas, labels, title=None, band_hz=None):
    """Largest (solid) and smallest (dashed) singular values against frequency.

    Parameters
    ----------
    omega : ndarray
        Angular frequencies [rad/s]; plotted in Hz.
    sigmas : sequence of ndarray, shape (len(omega), k)
        Singular values of each system, largest first (a SISO system has one
        column, its gain).
    labels : sequence of str
        One per system.
    band_hz : float, optional
        The model's converged band [Hz]; above it shaded.
    """
    plt = pyplot()
    f = np.asarray(omega) / (2 * np.pi)
    fig, ax = plt.subplots(figsize=(7, 4))
    for k, (sigma, label) in enumerate(zip(sigmas, labels)):
        sigma = _columns(sigma)
        ax.semilogx(f, _db(sigma[:, 0]), lw=1.1, color=f"C{k}", label=f"{label}: sigma_max")
        if sigma.shape[1] > 1:
            ax.semilogx(f, _db(sigma[:, -1]), "--", lw=0.9, color=f"C{k}", label=f"{label}: sigma_min")
    shade_beyond_band((ax,), band_hz)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("singular value [dB]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")
    if title:
        ax.set_title(title)
    return finish(fig)


def save(fig, path, dpi=120):
    """Write a figure to ``path``, replaced whole or not at all (format: the suffix, else matplotlib's default), and
    close it; a PNG at zlib level 3 (the default 6: 60 % slower, 7 % smaller)."""
    import matplotlib.pyplot as plt

    kind = Path(path).suffix.lower().lstrip(".") or plt.rcParams["savefig.format"]
    with replacing(path) as temporary:
        fig.savefig(temporary, dpi=dpi, format=kind, **({"pil_kwargs": {"compress_level": 3}} if kind == "png" else {}))
    plt.close(fig)
    return path


def _legend(ax, **kwargs):
    """A legend only where something is labelled."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**kwargs)


def legend_beside(ax, **kwargs):
    """A legend right of ``ax``, never over the data, where something is labelled."""
    _legend(ax, fontsize="x-small", loc="upper left", bbox_to_anchor=(1.01, 1.0), **kwargs)


def _flagged_legend(ax, flags):
    """A legend beside ``ax`` (never over the data) where something is labelled, ending with ``flags``: each a
    red entry marked ``!`` whose handle's ``gid`` is :data:`BEYOND_LIMIT`."""
    flags = list(flags)
    for flag in flags:
        ax.plot([], [], ls="none", marker="$!$", color="tab:red", gid=BEYOND_LIMIT, label=flag)
    legend_beside(ax)
    for text in ax.get_legend().get_texts()[-len(flags):] if flags else ():
        text.set_color("tab:red")


#: The ``gid`` of the span :func:`shade_beyond_band` draws.
BEYOND_BAND = "beyond converged band"

#: The smallest relative error :func:`convergence_plot` draws on its log axis: 0 and errors below it are drawn
#: at it, with open markers.
ERROR_FLOOR = 1e-16

#: The ``gid`` of the band tolerance's line on :func:`convergence_plot`.
BAND_TOLERANCE = "band tolerance"

#: The ``gid`` of the span of rounding errors :func:`convergence_plot` shades.
ROUNDING = "rounding"

#: The ``gid`` of the legend handle :func:`time_histories` draws for each flag (a response beyond a limit).
BEYOND_LIMIT = "beyond linear range"


def shade_beyond_band(axes, band_hz, axis="x"):
    """Shade, on frequency axes [Hz], what lies above a model's converged band (labelled on the first axes).

    Nothing when ``band_hz`` is None or above the axes' range; the span's
    ``gid`` is :data:`BEYOND_BAND`. ``axis``: which of each axes' axes is the
    frequency (``"y"`` for a Campbell diagram or a root locus).
    """
    if band_hz is None:
        return
    get, put, span = (("get_xlim", "set_xlim", "axvspan") if axis == "x" else ("get_ylim", "set_ylim", "axhspan"))
    for k, ax in enumerate(axes):
        low, high = getattr(ax, get)()
        if band_hz >= high:
            continue
        getattr(ax, span)(max(band_hz, low), high, color="0.55", alpha=0.18, lw=0, gid=BEYOND_BAND,
                          label="beyond the converged band" if k == 0 else None)
        getattr(ax, put)(low, high)
