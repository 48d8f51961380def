"""Figures: Campbell diagrams, mode shapes, convergence and Bode plots.

Computing lives elsewhere; these functions only draw what they are given and
return the matplotlib ``Figure``. matplotlib is imported when a function is
called, never when sawblade is imported.
"""

from __future__ import annotations

import numpy as np

__all__ = ["campbell", "mode_shapes", "plate_mode_shapes", "travelling_wave", "convergence_plot", "bode", "save"]


def _pyplot():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg") and not _interactive():
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _interactive():
    import sys

    return hasattr(sys, "ps1")


def _label(da):
    units = da.attrs.get("units", "")
    name = da.attrs.get("long_name", da.name)
    return f"{name} [{units}]" if units and units != "1" else str(name)


def campbell(dataset, hz=True, title=None):
    """Frequency and growth rate against the swept parameter.

    Parameters
    ----------
    dataset : xarray.Dataset
        A sweep (:func:`sawblade.sweep.modes_dataset`).
    hz : bool
        Frequencies in Hz (else rad/s).
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        Upper axes: frequency of each tracked mode; lower: growth rate. Values
        of the parameter where a mode diverges or flutters are shaded.
    """
    plt = _pyplot()
    name = dataset.attrs["parameter"]
    x = dataset[name]
    freq = dataset["frequency_hz" if hz else "frequency"]
    grow = dataset["growth_rate"]
    unstable = (dataset["instability"] > 0).any("mode").values
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(7, 6), gridspec_kw={"height_ratios": [2, 1]})
    for k, mode in enumerate(dataset["mode"].values):
        line, = top.plot(x, freq.sel(mode=mode), lw=1.4, label=f"mode {mode}")
        bottom.plot(x, grow.sel(mode=mode), lw=1.2, color=line.get_color())
    for ax in (top, bottom):
        _shade(ax, x.values, unstable)
        ax.grid(True, alpha=0.3)
    top.set_ylabel(_label(freq))
    bottom.set_ylabel(_label(grow))
    bottom.set_xlabel(_label(x))
    bottom.axhline(0.0, color="k", lw=0.6)
    top.legend(fontsize="small", ncol=2)
    if title:
        top.set_title(title)
    fig.tight_layout()
    return fig


def _shade(ax, x, mask):
    if not mask.any():
        return
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.astype(int), [0]))))
    for start, stop in zip(edges[::2], edges[1::2]):
        lo = x[start]
        hi = x[min(stop, x.size - 1)]
        ax.axvspan(lo, hi, color="tab:red", alpha=0.12, lw=0)


def mode_shapes(modes, span, count=4, points=201, title=None):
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

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    count = min(count, len(modes))
    x = np.linspace(0.0, span, points)
    w = modes.shapes(x)
    fig, axes = plt.subplots(count, 1, sharex=True, figsize=(7, 1.7 * count + 0.6), squeeze=False)
    for k, ax in enumerate(axes[:, 0]):
        ax.plot(x, w[:, k].real, label="real part")
        ax.plot(x, w[:, k].imag, "--", label="imaginary part")
        f = modes.frequencies_hz[k]
        s = modes.growth_rates[k]
        ax.set_ylabel(f"mode {k + 1}")
        ax.set_title(f"{f:.2f} Hz, growth rate {s:.3g} 1/s", fontsize="small", loc="right")
        ax.axhline(0, color="k", lw=0.5)
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize="small")
    axes[-1, 0].set_xlabel("x [m]")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def travelling_wave(modes, span, mode=0, steps=12, points=201, edge_y=None):
    """Snapshots of one complex mode over a period: the wave travels against the band.

    Parameters
    ----------
    edge_y : float, optional
        For a plate: the line ``y = edge_y`` [m] along which the motion is drawn.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    x = np.linspace(0.0, span, points)
    where = x if edge_y is None else np.column_stack([x, np.full_like(x, edge_y)])
    t, w = modes.motion(where, mode=mode, steps=steps)
    fig, ax = plt.subplots(figsize=(7, 3))
    colours = plt.cm.viridis(np.linspace(0, 1, steps))
    for k in range(steps):
        ax.plot(x, w[k], color=colours[k], lw=1)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("w / max|w|")
    ax.set_title(f"mode {mode + 1} over one period ({modes.frequencies_hz[mode]:.2f} Hz), dark to light")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig


def plate_mode_shapes(modes, span, width, count=4, nx=81, ny=25, title=None):
    """Contour plots of complex plate modes: real part, imaginary part, nodal lines.

    Parameters
    ----------
    modes : Modes
        Eigenmodes of a plate model (shape functions of ``(x, y)`` points).
    span, width : float
        Plate size l, b [m].
    count : int
        Number of modes (rows).

    Returns
    -------
    matplotlib.figure.Figure
        For each mode, the real and the imaginary parts (90 degrees apart in
        time) with their zero contours (nodal lines) in black.
    """
    plt = _pyplot()
    count = min(count, len(modes))
    x, y = np.linspace(0.0, span, nx), np.linspace(0.0, width, ny)
    gx, gy = np.meshgrid(x, y, indexing="ij")
    w = modes.shapes(np.column_stack([gx.ravel(), gy.ravel()]))
    aspect = max(width / span, 0.12)
    fig, axes = plt.subplots(count, 2, figsize=(9, (1.1 + 3.6 * aspect) * count + 0.5), squeeze=False,
                             sharex=True, sharey=True)
    for k in range(count):
        shape = w[:, k].reshape(gx.shape)
        for j, (part, label) in enumerate(((shape.real, "real"), (shape.imag, "imaginary"))):
            ax = axes[k, j]
            levels = np.linspace(-1.0, 1.0, 21)
            ax.contourf(gx, gy, np.clip(part, -1, 1), levels=levels, cmap="RdBu_r")
            if np.ptp(part) > 1e-6:
                ax.contour(gx, gy, part, levels=[0.0], colors="k", linewidths=0.8)
            ax.set_aspect("equal")
            ax.set_title(f"mode {k + 1}, {label} part ({modes.frequencies_hz[k]:.2f} Hz)", fontsize="small")
    for ax in axes[-1]:
        ax.set_xlabel("x [m]")
    for ax in axes[:, 0]:
        ax.set_ylabel("y [m]")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def convergence_plot(dataset, title=None):
    """Relative eigenvalue error against the number of terms, per basis and mode.

    Parameters
    ----------
    dataset : xarray.Dataset
        From :func:`sawblade.convergence.convergence`.
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    styles = {"polynomial": "-o", "sine": "--s"}
    err = dataset["relative_error"]
    floor = 1e-16
    for basis in dataset["basis"].values:
        for k, mode in enumerate(dataset["mode"].values):
            y = np.maximum(err.sel(basis=basis, mode=mode).values, floor)
            ax.loglog(dataset["terms"], y, styles.get(str(basis), "-"), ms=3, color=f"C{k}",
                      label=f"{basis}, mode {mode}" if k < 3 or basis == dataset["basis"].values[0] else None)
    ax.set_xlabel("number of terms")
    ax.set_ylabel("relative eigenvalue error")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="x-small", ncol=2)
    ax.set_title(title or f"against {dataset.attrs.get('reference_basis')} "
                          f"basis with {dataset.attrs.get('reference_terms')} terms", fontsize="small")
    fig.tight_layout()
    return fig


def bode(omega, response, labels=None, title=None):
    """Bode plot of frequency responses.

    Parameters
    ----------
    omega : ndarray
        Angular frequencies [rad/s]; plotted in Hz.
    response : ndarray, shape (len(omega),) or (len(omega), curves)
        Complex responses.
    labels : sequence of str, optional
        One per curve.
    """
    plt = _pyplot()
    H = np.asarray(response)
    if H.ndim == 1:
        H = H[:, None]
    f = np.asarray(omega) / (2 * np.pi)
    fig, (mag, ph) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    for k in range(H.shape[1]):
        label = labels[k] if labels else None
        mag.semilogx(f, 20 * np.log10(np.maximum(np.abs(H[:, k]), 1e-300)), label=label)
        ph.semilogx(f, np.degrees(np.unwrap(np.angle(H[:, k]))))
    mag.set_ylabel("magnitude [dB]")
    ph.set_ylabel("phase [deg]")
    ph.set_xlabel("frequency [Hz]")
    for ax in (mag, ph):
        ax.grid(True, which="both", alpha=0.3)
    if labels:
        mag.legend(fontsize="small")
    if title:
        mag.set_title(title)
    fig.tight_layout()
    return fig


def save(fig, path, dpi=120):
    """Write a figure to ``path`` and close it."""
    fig.savefig(path, dpi=dpi)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path
