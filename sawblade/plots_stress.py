"""Figures of the in-plane stress fields: contour plots and the Fourier load's convergence.

They draw what they are given (the fields of :mod:`sawblade.stress`, the
convergence study of :mod:`sawblade.stress_convergence`) and return the
matplotlib ``Figure``; matplotlib is imported when a function is called.
"""

from __future__ import annotations

import numpy as np

from .errors import StudyError
from .plots import finish, pyplot

__all__ = ["plot_stress", "plot_fourier_convergence"]


def plot_stress(field, span, width, components=None, points=(161, 61), levels=21, title=None):
    """Contour plots of the stress resultants over the span (thesis figures 3.6, 3.11, 3.12).

    Parameters
    ----------
    field : StressField
        The field to draw.
    span, width : float
        l and b [m]: the plotted rectangle.
    components : sequence of str
        Any of ``'N_x'``, ``'N_xy'``, ``'N_y'``, one panel each.
    points : (int, int)
        Grid points along and across.
    levels : int
        Contour levels.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        One filled-contour panel per component [N/m], x along the band
        (travel to the right), y across (cutting edge at the bottom). The grid
        stays clear of the cutting edge's singular points.

    Examples
    --------
    Figure 3.11, cutting from ``0.3 l`` to ``0.8 l``, with a feed load:

    >>> import sawblade.stress as st
    >>> field = st.cutting(1.0, 0.25, 0.3, 0.8, tangential=1.0, normal=0.5)
    >>> from sawblade.plots_stress import plot_stress
    >>> fig = plot_stress(field, 1.0, 0.25)
    """
    from .stress import COMPONENTS

    components = COMPONENTS if components is None else components
    for c in components:
        if c not in COMPONENTS:
            raise StudyError(f"components: {c!r} is not one of {', '.join(COMPONENTS)}")
    plt = pyplot()
    # cell centres along x: never exactly on a segment end
    xs = (np.arange(points[0]) + 0.5) * span / points[0]
    ys = np.linspace(0.0, width, points[1])
    gx, gy = np.meshgrid(xs, ys, indexing="xy")
    values = dict(zip(COMPONENTS, field(gx, gy)))
    fig, axes = plt.subplots(len(components), 1, sharex=True, squeeze=False,
                             figsize=(7.5, 1.0 + 2.0 * len(components)))
    for ax, c in zip(axes[:, 0], components):
        z = np.where(np.isfinite(values[c]), values[c], np.nan)
        top = np.nanmax(np.abs(z)) if np.isfinite(z).any() else 0.0
        if top == 0.0 or np.nanmax(z) - np.nanmin(z) <= 1e-12 * top:
            shown = ax.pcolormesh(gx, gy, z, cmap="RdBu_r", vmin=-max(top, 1e-300), vmax=max(top, 1e-300))
        else:
            symmetric = np.nanmin(z) < 0.0 < np.nanmax(z)
            shown = ax.contourf(gx, gy, z, levels=levels, cmap="RdBu_r",
                                vmin=-top if symmetric else None, vmax=top if symmetric else None)
        fig.colorbar(shown, ax=ax, label=f"{c} [N/m]")
        ax.set_ylabel("y [m]")
        ax.set_title(c, fontsize="medium")
    axes[-1, 0].set_xlabel("x [m]")
    if title:
        fig.suptitle(title)
    return finish(fig)


def plot_fourier_convergence(span, width, x1, x2, terms=(25, 50, 100, 200, 400, 800), part="tangential",
                             shown=(25, 100, 400), period=None, title=None):
    """The Fourier representation of the cutting load and its convergence (thesis figure 3.14).

    Parameters
    ----------
    span, width : float
        l and b [m].
    x1, x2 : float
        Loaded segment [m].
    terms : sequence of int
        Numbers of terms for the convergence panel.
    part : {'tangential', 'normal'}
        Which traction.
    shown : sequence of int
        Numbers of terms whose edge traction (plain series) is drawn.
    period : float, optional
        Period L [m] (default ``l + 10 b``).
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        Left: the traction on the cutting edge from the plain series with
        ``shown`` terms against the uniform segment load (the Gibbs overshoot at
        its ends). Right: the errors of :func:`fourier_convergence` against the
        number of terms, log-log, for the plain series (interior, loaded edge,
        resultants, with fitted algebraic rates) and the accelerated one.
    """
    from .stress import cutting_normal, cutting_tangential
    from .stress_convergence import fourier_convergence

    plt = pyplot()
    make = cutting_tangential if part == "tangential" else cutting_normal
    plain = fourier_convergence(span, width, x1, x2, terms, part=part, period=period)
    fast = fourier_convergence(span, width, x1, x2, terms, part=part, period=period, accelerated=True)
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
    xs = np.linspace(0.0, span, 1201)
    for n in shown:
        _, nxy, ny = make(span, width, x1, x2, int(n), period, False)(xs, 0.0)
        left.plot(xs, nxy if part == "tangential" else -ny, lw=1.0, label=f"{n} terms")
    left.plot(xs, ((xs >= x1) & (xs <= x2)).astype(float), "k--", lw=0.8, label="applied")
    left.set_xlabel("x [m]")
    left.set_ylabel("edge traction per unit load")
    left.legend(fontsize="small")
    right.loglog(plain.terms, np.maximum(plain.interior, 1e-17), "o-",
                 label=f"interior, y >= b/10 (~exp({plain.exponential_rate('interior'):.3f} N))")
    for name, label in (("edge", "loaded edge"), ("force", "resultants")):
        err = np.maximum(getattr(plain, name), 1e-17)
        right.loglog(plain.terms, err, "o-", label=f"{label} (~N^{plain.rate(name):.1f})")
    right.loglog(fast.terms, np.maximum(fast.interior, 1e-17), "k^--", label="accelerated, interior")
    from matplotlib.ticker import NullFormatter

    right.set_xticks(list(plain.terms))
    right.set_xticklabels([str(n) for n in plain.terms])
    right.xaxis.set_minor_formatter(NullFormatter())
    right.set_xlabel("Fourier terms")
    right.set_ylabel("relative error")
    right.grid(True, which="both", alpha=0.3)
    right.legend(fontsize="small")
    if title:
        fig.suptitle(title)
    return finish(fig)
