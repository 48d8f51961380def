"""Modes of the three-span guided blade against single-span models of its spans (thesis figure 3.18).

Physics. Between the wheels' tangent points (2 m) the band is held by two
guides at 0.6 and 1.4 m: an upstream non-cutting span (0.6 m), the cutting
span (0.8 m) and a downstream non-cutting span (0.6 m). A guide holds the
deflection (w = 0 across the width) but not the slope or the moment, so the
three spans are one coupled plate. Still, the spans have different natural
frequencies, so each mode keeps its motion mostly in one span and its
frequency is close to that of the span alone, simply supported at both
ends; the neighbours add a little rotational restraint at the guides, which
raises it slightly. The two outer spans are equally long: their modes come
in pairs (both spans moving, nearly in and out of phase) split by the weak
coupling through the cutting span.

What is computed. The first 12 modes of the three-span blade (line
constraints at the guides); for each, the share of ``int |w|^2 dA`` on a
grid that lies in each span, and its class: "cutting" or "outer" when more
than 90 % lies in the cutting span or in the two outer spans together,
"mixed" otherwise; the frequency of the nearest mode of the matching single
span (0.8 m for cutting modes, 0.6 m for outer ones) and the relative
difference; the splitting of the outer pairs; convergence of the three-span
frequencies between two discretisations.

Figures (``main(out_dir)``): ``fig3_18_single_vs_three_span.png``: the first
6 three-span modes (real part, nodal lines, guides dashed) above the first
modes of the two single spans drawn at their places.

What to look for. Every one of the first 12 modes localises (above 97 % in
its span or spans) and matches a single-span mode in shape (MAC above
0.998). Five are cutting-span modes (67.5, 73.4, 137.4, 148.7, 150.7 Hz
against 65.9, 71.7, 133.8, 145.2, 149.8 Hz for the 0.8 m span alone) and
seven are outer ones, in pairs split by 0.1-0.2 Hz (89.7/89.9, 97.4/97.6,
168.1/168.2 Hz and 183.8 Hz against 88.2, 95.9, 167.1 and 181.2 Hz for the
0.6 m span alone), each shared exactly half and half between the two outer
spans. The three-span frequencies are 0.6-2.6 % above the single spans',
never below: close, not equal, because the slope carries over the guides and
the neighbouring spans resist it.

Steel blade 250 mm x 1.5 mm, R0 = 37.5 kN, roll tensioned to 20 kN/m,
45 m/s, hanging counterweight (eta = 1); 40 x 8 terms for the three-span
blade, 16 x 8 for the single spans.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import sawblade as sb
from sawblade.plate import PlateSystem

LENGTH, WIDTH, THICKNESS = 2.0, 0.25, 1.5e-3
GUIDES = (0.6, 1.4)
OPERATION = sb.Operation(tension=37.5e3, speed=45.0, eta=1.0)
STRESS = sb.Stress(tensioning=20e3)
MODES = 12
LOCALISED = 0.9
SPAN_NAMES = ("upstream", "cutting", "downstream")


def blade(span):
    return sb.Blade(model="plate", span=span, width=WIDTH, thickness=THICKNESS)


def three_span(terms=(40, 8)):
    """The 2 m blade held by line guides at :data:`GUIDES`."""
    held = [sb.Guide(at, name=f"guide[{k}]") for k, at in enumerate(GUIDES)]
    return PlateSystem(blade(LENGTH), OPERATION, discretisation=sb.Discretisation("polynomial", terms),
                       guides=held, stress=STRESS)


def single_span(span, terms=(16, 8)):
    """One span of the given length [m] alone, simply supported at both ends."""
    return PlateSystem(blade(span), OPERATION, discretisation=sb.Discretisation("polynomial", terms), stress=STRESS)


def span_shares(m, modes, nx=401, ny=21):
    """Share of each mode's ``int |w|^2 dA`` in each span, shape (3, modes) (trapezoidal rule on a grid)."""
    x, y = np.linspace(0.0, LENGTH, nx), np.linspace(0.0, WIDTH, ny)
    gx, gy = np.meshgrid(x, y, indexing="ij")
    w = m.shape_functions(np.column_stack([gx.ravel(), gy.ravel()])) @ modes.vectors
    across = np.trapezoid(np.abs(w.reshape(nx, ny, -1)) ** 2, y, axis=1)
    edges = (0.0, *GUIDES, LENGTH)
    parts = []
    for a, b in zip(edges[:-1], edges[1:]):
        inside = (x >= a) & (x <= b)
        parts.append(np.trapezoid(across[inside], x[inside], axis=0))
    parts = np.array(parts)
    return parts / parts.sum(axis=0)


def counterpart(m, modes, k, single, single_modes, offset, nx=81, ny=11):
    """The single-span mode most like mode ``k`` of the three spans over that span, and their MAC.

    Shapes are compared on a grid over the single span placed at ``offset``
    [m] along the band (MAC: 1 for the same complex shape).
    """
    span = single.blade.span
    x, y = np.linspace(0.0, span, nx), np.linspace(0.0, WIDTH, ny)
    gx, gy = np.meshgrid(x, y, indexing="ij")
    local = np.column_stack([gx.ravel(), gy.ravel()])
    there = m.shape_functions(local + [offset, 0.0]) @ modes.vectors[:, k]
    alone = single.shape_functions(local) @ single_modes.vectors
    mac = np.abs(alone.conj().T @ there) ** 2 / (np.linalg.norm(alone, axis=0) ** 2 * np.linalg.norm(there) ** 2)
    j = int(np.argmax(mac))
    return j, float(mac[j])


def main(out_dir=None, terms=((40, 8), (48, 8))):
    """Localisation of the three-span modes and their single-span counterparts.

    Parameters
    ----------
    out_dir : path, optional
        Where to write the figure (none if omitted).
    terms : sequence of (int, int)
        Discretisations of the three-span blade; the first is the reference,
        the others measure convergence.

    Returns
    -------
    dict
        ``frequencies_hz`` (first 12, three spans); ``shares`` (per span name,
        per mode); ``classes`` ("cutting", "outer", "mixed"); ``single_hz``
        (first 8 of the 0.8 m and of the 0.6 m span); ``counterpart_hz``,
        ``relative_difference`` and ``counterpart_mac`` (per mode: the mode of
        its class's single span with the most similar shape over that span,
        the relative frequency difference and the shapes' MAC; None for mixed
        modes); ``outer_pair_splitting_hz``
        (frequency difference of consecutive outer modes paired up);
        ``outer_balance`` (per outer mode, upstream share over the two outer
        shares); ``convergence`` (largest relative change of the 12
        frequencies between the discretisations).
    """
    m = three_span(terms[0])
    modes = m.modes(MODES)
    f = modes.frequencies_hz
    shares = span_shares(m, modes)
    outer = shares[0] + shares[2]
    classes = np.where(shares[1] > LOCALISED, "cutting", np.where(outer > LOCALISED, "outer", "mixed"))
    singles = {"cutting": single_span(GUIDES[1] - GUIDES[0]), "outer": single_span(GUIDES[0])}
    single_modes = {name: s.modes(8) for name, s in singles.items()}
    offsets = {"cutting": GUIDES[0], "outer": 0.0}
    nearest, difference, macs = [], [], []
    for k, (fk, kind) in enumerate(zip(f, classes)):
        if kind == "mixed":
            nearest.append(None)
            difference.append(None)
            macs.append(None)
            continue
        kind = str(kind)
        j, mac = counterpart(m, modes, k, singles[kind], single_modes[kind], offsets[kind])
        ref = single_modes[kind].frequencies_hz[j]
        nearest.append(float(ref))
        difference.append(float(fk / ref - 1.0))
        macs.append(mac)
    outer_f = f[classes == "outer"]
    pairs = [float(b - a) for a, b in zip(outer_f[::2], outer_f[1::2])]
    changes = [np.abs(three_span(t).modes(MODES).frequencies_hz / f - 1.0).max() for t in terms[1:]]
    result = {
        "frequencies_hz": f.tolist(),
        "shares": {name: shares[k].tolist() for k, name in enumerate(SPAN_NAMES)},
        "classes": classes.tolist(),
        "single_hz": {"cutting (0.8 m)": single_modes["cutting"].frequencies_hz.tolist(),
                      "outer (0.6 m)": single_modes["outer"].frequencies_hz.tolist()},
        "counterpart_hz": nearest,
        "relative_difference": difference,
        "counterpart_mac": macs,
        "outer_pair_splitting_hz": pairs,
        "outer_balance": (shares[0][classes == "outer"] / outer[classes == "outer"]).tolist(),
        "convergence": float(max(changes)) if changes else None,
    }
    if out_dir is not None:
        _plot(Path(out_dir), m, modes, classes, singles)
    return result


def _plot(out, m, modes, classes, singles, count=6):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sawblade import plots

    out.mkdir(parents=True, exist_ok=True)
    rows = count + 2
    fig, axes = plt.subplots(rows, 1, figsize=(10, 1.25 * rows + 0.8), sharex=True)
    x, y = np.linspace(0.0, LENGTH, 321), np.linspace(0.0, WIDTH, 31)
    gx, gy = np.meshgrid(x, y, indexing="ij")
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    w = modes.shapes(pts).real.reshape(x.size, y.size, -1)

    def draw(ax, field, title):
        ax.contourf(gx, gy, field, levels=np.linspace(-1.0, 1.0, 21), cmap="RdBu_r")
        if np.ptp(field) > 1e-6:
            ax.contour(gx, gy, field, levels=[0.0], colors="k", linewidths=0.7)
        for g in GUIDES:
            ax.axvline(g, color="k", ls="--", lw=0.9)
        ax.set_aspect("equal")
        ax.set_yticks([])
        ax.set_title(title, fontsize="small", loc="left")

    for k in range(count):
        draw(axes[k], np.clip(w[:, :, k], -1, 1),
             f"three spans, mode {k + 1}: {modes.frequencies_hz[k]:.2f} Hz ({classes[k]})")
    # single spans drawn where they sit in the band: the cutting span in the middle, an outer span upstream
    for ax, (name, s), offset in zip(axes[count:], singles.items(), (GUIDES[0], 0.0)):
        single = s.modes(2)
        span = s.blade.span
        inside = (x >= offset) & (x <= offset + span)
        local = np.column_stack([gx[inside].ravel() - offset, gy[inside].ravel()])
        field = np.zeros_like(gx)
        field[inside] = single.shapes(local)[:, 0].real.reshape(inside.sum(), y.size)
        draw(ax, field, f"single {name} span ({span:g} m) alone, mode 1: {single.frequencies_hz[0]:.2f} Hz")
    axes[-1].set_xlabel("x [m] (guides dashed)")
    fig.suptitle(f"Three-span blade against single spans, {OPERATION.speed:g} m/s", fontsize="medium")
    fig.tight_layout()
    plots.save(fig, out / "fig3_18_single_vs_three_span.png")


if __name__ == "__main__":
    sb.limit_blas_threads()  # one BLAS thread (SAWBLADE_BLAS_THREADS), as the sawblade command
    import pprint

    pprint.pprint(main("figures"))
