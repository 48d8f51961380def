"""The placement figure: candidate actuator-sensor positions coloured by what their designs certify.

It draws what it is given (:func:`sawblade.studies.placement.placement_section`
computes the values and the mode shapes) and returns the matplotlib ``Figure``.
"""

from __future__ import annotations

import math

import numpy as np

from .plots import finish, pyplot

__all__ = ["placement_map"]

#: line styles of the screened modes' nodal lines (cycled)
_STYLES = ("-", "--", "-.", ":")


def _finite(candidates):
    return [c for c in candidates if not c["screened"] and math.isfinite(c["value"])]


def _markers(ax, candidates, xy, norm, cmap, label):
    """Candidates on ``ax`` at ``xy(c)``: filled by value, crosses where screened, rings where the design failed;
    the study's own position ringed in black, the best one starred. Returns the mappable of the colours."""
    good = _finite(candidates)
    mappable = None
    if good:
        pts = np.array([xy(c) for c in good], dtype=float)
        mappable = ax.scatter(pts[:, 0], pts[:, 1], c=[c["value"] for c in good], cmap=cmap, norm=norm, s=70,
                              edgecolors="0.3", linewidths=0.6, zorder=4, label=label)
    screened = [c for c in candidates if c["screened"]]
    if screened:
        pts = np.array([xy(c) for c in screened], dtype=float)
        ax.scatter(pts[:, 0], pts[:, 1], marker="x", color="0.35", s=60, zorder=4, label="screened: on a node")
    failed = [c for c in candidates if not c["screened"] and not math.isfinite(c["value"])]
    if failed:
        pts = np.array([xy(c) for c in failed], dtype=float)
        ax.scatter(pts[:, 0], pts[:, 1], marker="o", facecolors="none", edgecolors="tab:red", s=70, zorder=4,
                   label="design failed")
    for c in candidates:
        if c["baseline"]:
            x, y = xy(c)
            ax.scatter([x], [y], marker="o", facecolors="none", edgecolors="k", s=220, linewidths=1.4, zorder=5,
                       label="the study's position")
        if c["best"]:
            x, y = xy(c)
            ax.scatter([x], [y], marker="*", color="k", s=140, zorder=6, label="best")
    return mappable


def placement_map(candidates, span, width=None, shapes=None, label="certified value", title=None):
    """Candidate positions along the span (beam) or on the plate, coloured by their certified values.

    Parameters
    ----------
    candidates : list of dict
        Each with ``at`` (``x`` [m], or ``(x, y)`` [m] on a plate), ``value``
        (the certified value; nan where there is none), ``screened``,
        ``baseline`` and ``best`` (bools).
    span : float
        [m].
    width : float, optional
        [m]; given for a plate.
    shapes : dict, optional
        The screened modes: ``x`` [m] (and ``y`` [m] on a plate), ``values``
        (one array per mode, shape ``(len(x),)`` or ``(len(x), len(y))``) and
        ``labels`` (one per mode). On a plate their zero contours (nodal lines)
        are drawn; along a beam the shapes themselves, scaled to a largest
        amplitude of 1, above the values (the candidates' positions as grey lines).
    label : str
        What the values are (with their unit), for the colour bar and axis.
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = pyplot()
    good = _finite(candidates)
    values = [c["value"] for c in good]
    norm = plt.Normalize(min(values), max(values) if max(values) > min(values) else min(values) + 1.0) \
        if values else None
    cmap = "viridis"
    if width is not None:
        aspect = max(width / span, 0.15)
        fig, ax = plt.subplots(figsize=(9, 2.2 + 7.0 * aspect))
        ax.add_patch(plt.Rectangle((0.0, 0.0), span, width, fill=False, edgecolor="k", linewidth=1.0))
        if shapes is not None:
            gx, gy = np.meshgrid(shapes["x"], shapes["y"], indexing="ij")
            for k, (w, name) in enumerate(zip(shapes["values"], shapes["labels"])):
                w = np.asarray(w, dtype=float)
                scale = 1e-9 * np.max(np.abs(w))
                if not (np.min(w) < -scale and np.max(w) > scale):    # no sign change inside: no nodal line
                    continue
                color = f"C{k % 10}"
                ax.contour(gx, gy, w, levels=[0.0], colors=color, linewidths=1.0, linestyles=_STYLES[k % 4])
                ax.plot([], [], color=color, ls=_STYLES[k % 4], lw=1.0, label=f"nodal line, {name}")
        mappable = _markers(ax, candidates, lambda c: c["at"], norm, cmap, label)
        ax.set_xlim(-0.02 * span, 1.02 * span)
        ax.set_ylim(-0.05 * width, 1.05 * width)
        ax.set_aspect("equal")
        ax.set_xlabel("x along the span [m]")
        ax.set_ylabel("y across the width [m]")
    else:
        fig, (top, ax) = plt.subplots(2, 1, figsize=(8, 5.6), sharex=True, height_ratios=(1.0, 1.3))
        if shapes is not None:
            for k, (w, name) in enumerate(zip(shapes["values"], shapes["labels"])):
                w = np.asarray(w, dtype=float)
                top.plot(shapes["x"], w / max(np.max(np.abs(w)), 1e-300), color=f"C{k % 10}", ls=_STYLES[k % 4],
                         label=name)
        top.axhline(0.0, color="0.6", lw=0.6)
        for c in candidates:
            top.axvline(c["at"], color="0.75", lw=0.8, zorder=0)
        top.set_ylabel("mode shape")
        if shapes is not None:
            top.legend(fontsize="small", loc="upper right")
        level = min(values) if values else 0.0
        shown = [dict(c, y=c["value"] if c in good else level) for c in candidates]
        mappable = _markers(ax, shown, lambda c: (c["at"], c["y"]), norm, cmap, label)
        ax.set_xlim(0.0, span)
        ax.set_xlabel("x along the span [m]")
        ax.set_ylabel(label)
    if mappable is not None and width is not None:   # along a beam the values have their own axis
        from mpl_toolkits.axes_grid1 import make_axes_locatable

        cax = make_axes_locatable(ax).append_axes("right", size="2.5%", pad=0.15)   # as tall as the plate
        fig.colorbar(mappable, cax=cax, label=label)
        for c in _finite(candidates):
            ax.annotate(f"{c['value']:.5g}", c["at"], xytext=(0, 7), textcoords="offset points", ha="center",
                        va="bottom", fontsize="x-small")
    handles, names = ax.get_legend_handles_labels()
    unique = {n: h for h, n in zip(handles, names) if n != label}
    if unique:
        ax.legend(unique.values(), unique.keys(), fontsize="small", loc="upper left", bbox_to_anchor=(0.0, -0.18),
                  ncol=3, frameon=False)
    if title:
        fig.suptitle(title)
    return finish(fig)
