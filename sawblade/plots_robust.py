"""Figures of controllers judged over parameters: robustness grids with their certified ranges, root loci and
stability limits, and the convergence of an envelope design.

They draw what they are given and compute nothing; matplotlib is imported when a
function is called (:func:`sawblade.plots.pyplot`).
"""

from __future__ import annotations

import numpy as np

from .plots import DASHES, MARKERS, axis_label, finish, legend_beside, line_style, pyplot, shade_beyond_band

__all__ = ["robustness", "stability_limits", "envelope_history", "CERTIFIED"]


#: How the open loop is drawn beside closed loops: grey, wide, faint.
_OPEN_LOOP = {"color": "0.45", "lw": 2.4, "alpha": 0.45}


def _log_margin_axis(ax, margins):
    """``b(P, K)`` on a log axis down to below its smallest positive value, so that 0.02 can be read."""
    positive = np.asarray(margins, dtype=float)
    positive = positive[np.isfinite(positive) & (positive > 0)]
    low = min(0.5 * positive.min(), 0.01) if positive.size else 0.01
    ax.set_yscale("log")
    ax.set_ylim(max(low, 1e-6), 1.05)


def robustness(dataset, title=None, disturbance=0, certified=None):
    """Closed-loop H2 norm, ``b(P, K)`` with the nu-gap, and spectral abscissa over a grid.

    With peak gains in the dataset, a panel of the worst sinusoidal
    amplification (closed loop against open loop) is added.

    Parameters
    ----------
    dataset : xarray.Dataset
        From :func:`sawblade.robustness.robustness_grid`. The longest grid
        dimension is the abscissa; every combination of the others (for
        instance ``eta = 1`` and ``eta = 0``) is a line style; each controller
        has its colour and marker.
    title : str, optional
    disturbance : int
        Which disturbance's H2 norm is drawn.
    certified : sequence of dict, optional
        Stability certified along the abscissa, not only at the samples: each
        ``{"loop": name, "label": row label, "stable": [[low, high], ...]}``
        (``stable`` None: undecided), a row of bars in a last panel (``gid``
        :data:`CERTIFIED`), in the loop's colour (the open loop grey).
    """
    import itertools

    plt = pyplot()
    dims = [d for d in dataset["stable"].dims if d != "controller"]
    x_dim = max(dims, key=lambda d: dataset.sizes[d])
    others = [d for d in dims if d != x_dim]
    x = dataset[x_dim].values
    margin = "stability_margin" in dataset
    peak = "peak_gain" in dataset
    panels = 2 + margin + peak
    rows = list(certified or ())
    heights = [2.4] * panels + ([0.25 * len(rows) + 0.3] if rows else [])
    fig, axes = plt.subplots(len(heights), 1, sharex=True, figsize=(9, sum(heights) + 0.6),
                             gridspec_kw={"height_ratios": heights})
    bars, axes = (axes[-1], axes[:-1]) if rows else (None, axes)
    ax_b = axes[1] if margin else None
    ax_peak = axes[1 + margin] if peak else None
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    names = [str(n) for n in dataset["controller"].values]
    combos = list(itertools.product(*(dataset[d].values for d in others)))
    for j, combo in enumerate(combos):
        where = dict(zip(others, combo))
        sub = dataset.sel(where)
        suffix = "".join(f", {k} = {v:g}" for k, v in where.items())
        style = DASHES[j % len(DASHES)]
        for i, name in enumerate(names):
            s = sub.sel(controller=name)
            look = {"color": colours[i % len(colours)], "marker": MARKERS[i % len(MARKERS)], "ms": 3.5,
                    "markevery": max(1, x.size // 15), "mfc": "white" if j else None}
            h2 = s["h2_norm"].isel(disturbance=disturbance).values
            axes[0].semilogy(x, np.where(np.isfinite(h2), h2, np.nan), style, label=f"{name}{suffix}", **look)
            if margin:
                ax_b.plot(x, s["stability_margin"].values, style, **look)
            if peak:
                g = s["peak_gain"].isel(disturbance=disturbance).values
                ax_peak.semilogy(x, np.where(np.isfinite(g), g, np.nan), style, **look)
            axes[-1].plot(x, s["spectral_abscissa"].values, style, **look)
        if "nugap" in sub and margin:
            gap = sub["nugap"].values
            off = " (0 at every point: below the log axis)" if not np.any(gap > 0) else ""
            ax_b.plot(x, gap, style, color="k", lw=1, label=f"nu-gap from design plant{suffix}{off}")
        if peak:
            g = sub["open_loop_peak_gain"].isel(disturbance=disturbance).values
            ax_peak.semilogy(x, np.where(np.isfinite(g), g, np.nan), style, **_OPEN_LOOP, label=f"open loop{suffix}")
        axes[-1].plot(x, sub["open_loop_abscissa"].values, style, **_OPEN_LOOP, label=f"open loop{suffix}")
    axes[0].set_ylabel("H2 norm [m/(N s^0.5)]")
    if margin:
        ax_b.set_ylabel("b(P, K)" + (", nu-gap" if "nugap" in dataset else "") + " (log)")
        _log_margin_axis(ax_b, dataset["stability_margin"].values)
    if peak:
        ax_peak.set_ylabel("peak gain [m/N]")
    axes[-1].axhline(0.0, color="k", lw=0.5)
    axes[-1].set_yscale("symlog", linthresh=1.0)
    axes[-1].set_ylabel("max Re(pole) [1/s]")
    if rows:
        _certified_bars(bars, rows, {n: colours[i % len(colours)] for i, n in enumerate(names)}, (x[0], x[-1]))
    (bars if rows else axes[-1]).set_xlabel(axis_label(dataset[x_dim]))
    for ax in axes:
        ax.grid(True, alpha=0.3)
        legend_beside(ax)
    if title:
        axes[0].set_title(title, fontsize="medium", wrap=True)    # wrapped within the figure, never clipped
    return finish(fig)


#: The ``gid`` of the bars of certified stability :func:`robustness` draws.
CERTIFIED = "certified stable"


def _certified_bars(ax, rows, colours, extent):
    """One row of bars per loop: where its stability is certified between the samples; hatched: undecided."""
    low, high = extent
    for k, row in enumerate(rows):
        y = len(rows) - 1 - k
        if row["stable"] is None:
            ax.broken_barh([(low, high - low)], (y - 0.35, 0.7), facecolor="none", edgecolor="0.5", hatch="///",
                           lw=0.5)
            ax.text(0.5 * (low + high), y, "undecided", ha="center", va="center", fontsize="x-small")
            continue
        colour = colours.get(row["loop"], _OPEN_LOOP["color"])
        spans = [(a, b - a) for a, b in row["stable"]]
        ax.broken_barh(spans, (y - 0.35, 0.7), color=colour, alpha=0.85, lw=0, gid=CERTIFIED)
        if not spans:
            ax.text(0.5 * (low + high), y, "stable nowhere", ha="center", va="center", fontsize="x-small")
        points = [a for a, width in spans if width <= 0]
        if points:     # a single stable value
            ax.plot(points, [y] * len(points), "|", color=colour, ms=8, gid=CERTIFIED)
    ax.set_yticks(range(len(rows)), [row["label"] for row in reversed(rows)], fontsize="x-small")
    ax.set_ylim(-0.6, len(rows) - 0.4)
    ax.set_ylabel("certified\nstable")
    ax.grid(True, axis="x", alpha=0.3)


def stability_limits(loci, curves=None, limits=None, title=None, band_hz=None):
    """Root loci, spectral abscissa, H2 norm and energy against a load, open and closed loop.

    Parameters
    ----------
    loci : dict
        ``{loop name: dataset}`` from :func:`sawblade.limits.root_locus` (the
        same parameter values in each).
    curves : dict, optional
        ``{loop name: dataset}`` from :func:`sawblade.closedloop.h2.h2_curves`.
    limits : dict, optional
        ``{loop name: value}``: the largest stable value, drawn as a marker line.
    title : str, optional
    band_hz : float, optional
        The model's converged band [Hz]: above it the root loci are shaded grey
        (:func:`shade_beyond_band`).
    """
    plt = pyplot()
    rows = 2 if curves else 1
    fig, axes = plt.subplots(rows, 2, figsize=(10, 3.6 * rows + 0.4), squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    locus_ax, abscissa_ax = axes[0]
    for i, (name, ds) in enumerate(loci.items()):
        colour = "0.4" if i == 0 else colours[(i - 1) % len(colours)]
        locus_ax.plot(ds["growth_rate"].values.ravel(), ds["frequency_hz"].values.ravel(), ".", ms=2, color=colour,
                      label=name)
        x = ds[ds["spectral_abscissa"].dims[0]]
        abscissa_ax.plot(x.values, ds["spectral_abscissa"].values, color=colour, label=name)
        if limits and np.isfinite(limits.get(name, np.inf)):
            for ax in ([abscissa_ax] + ([axes[1][0], axes[1][1]] if curves else [])):
                ax.axvline(limits[name], color=colour, lw=0.8, ls=":")
        if curves and name in curves:
            c = curves[name]
            cx = c[c["h2_deflection"].dims[0]].values
            h2 = c["h2_deflection"].isel(disturbance=0).values
            axes[1][0].semilogy(cx, np.where(np.isfinite(h2), h2, np.nan), color=colour, label=name)
            if "mean_energy" in c:
                e = c["mean_energy"].isel(disturbance=0).values
                axes[1][1].semilogy(cx, np.where(np.isfinite(e), e, np.nan), color=colour, label=name)
    locus_ax.axvline(0.0, color="k", lw=0.5)
    locus_ax.set_xlabel("growth rate Re(lambda) [1/s]")
    locus_ax.set_ylabel("frequency [Hz]")
    locus_ax.set_xscale("symlog", linthresh=1.0)
    shade_beyond_band((locus_ax,), band_hz, axis="y")
    locus_ax.legend(fontsize="x-small", markerscale=4)
    abscissa_ax.axhline(0.0, color="k", lw=0.5)
    abscissa_ax.set_yscale("symlog", linthresh=1.0)
    abscissa_ax.set_ylabel("max Re(lambda) [1/s]")
    abscissa_ax.set_xlabel(axis_label(next(iter(loci.values()))[next(iter(loci.values()))["spectral_abscissa"].dims[0]]))
    abscissa_ax.legend(fontsize="x-small")
    if curves:
        some = next(iter(curves.values()))
        for ax in axes[1]:
            ax.set_xlabel(axis_label(some[some["h2_deflection"].dims[0]]))
        axes[1][0].set_ylabel("H2 norm, deflection [m/(N s^0.5)]")
        axes[1][1].set_ylabel("mean energy per unit intensity [J/(N^2 s)]")
        axes[1][0].legend(fontsize="x-small")
    for ax in axes.ravel():
        ax.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    return finish(fig)


def envelope_history(history, ylabel="worst case over the design points", title=None, final=None):
    """The worst case of an envelope design against its iterations (BFGS on the max-function).

    Parameters
    ----------
    history : sequence of tuple
        ``(round, start, iteration, worst value)`` (None: not finite)
        (:attr:`sawblade.closedloop.envelope.EnvelopeDesign.history`): round 0 holds
        every start, the later rounds the warm restarts after a certificate added points.
    ylabel : str
        What the worst value is, with its unit.
    final : tuple, optional
        ``(value, label)``: the design's worst case as the report states it, a
        dotted line.

    Each start has its colour, dashes and markers; an iteration whose value is
    not finite (a design point's loop unstable) is marked ``x`` on the top edge.
    """
    from matplotlib.ticker import MaxNLocator

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8.5, 3.6))
    runs, offset = {}, 0
    for rnd, start, it, value in history:
        runs.setdefault((rnd, start), []).append((it, value))
    names = sorted({start for rnd, start in runs if rnd == 0}, key=lambda n: (n != "start", n))
    unbounded = []
    for (rnd, start), points in runs.items():
        it, value = (np.array([np.nan if x is None else x for x in v], dtype=float) for v in zip(*points))
        x = it if rnd == 0 else offset + it
        style = line_style(names.index(start), x.size) if rnd == 0 else \
            {"color": "k", "ls": "-", "marker": ".", "ms": 4, "markevery": max(1, x.size // 10)}
        label = start if rnd == 0 else (f"after certificate round {rnd}")
        ax.semilogy(x, np.where(np.isfinite(value), value, np.nan), label=label, lw=1.0, **style)
        unbounded += list(x[~np.isfinite(value)])
        if rnd > 0:
            ax.axvline(offset, color="0.6", lw=0.6, ls=":")
        offset = max(offset, float(x.max()) + 1.0)
    if final is not None:
        ax.axhline(final[0], color="0.2", lw=0.9, ls=":", label=final[1])
    if unbounded:
        ax.plot(unbounded, np.ones(len(unbounded)), "x", color="tab:red", ms=5, clip_on=False,
                transform=ax.get_xaxis_transform(), label="not finite (a design point's loop unstable)")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("iteration (rounds after the first: continued from the best start)")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3, which="both")
    legend_beside(ax)
    if title:
        ax.set_title(title, fontsize="small", wrap=True)     # wrapped within the figure, never clipped
    return finish(fig)
