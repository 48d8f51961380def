"""Frequencies of a guided wide blade against the length of its cutting span (thesis figure 3.17).

Physics. From wheel to wheel the band is 2 m long; two guides hold it
laterally (w = 0 across the whole width) and split it into an upstream
non-cutting span, the cutting span between the guides, and a downstream
non-cutting span. Moving the guides apart lengthens the cutting span and
shortens the other two. A guide stops the deflection but not the slope, so
the spans stay coupled: each mode lives mostly in one span (or, for the two
equal outer spans, in both at once) and its frequency is close to, and a
little above, that of a simply supported span of the same length, because
its neighbours resist the rotation over the guides. The cutting-span modes
fall roughly like 1/s with the cutting-span length s (tension dominated);
the outer-span modes rise as those spans shorten; where the two families
would cross (s = 2/3 m, three equal spans) they veer apart instead.

What is computed. For cutting-span lengths s = 0.6..1.0 m with the guides
placed symmetrically at x = 1 -+ s/2: the first 8 modes of the guided blade,
followed from one length to the next by their shapes on a fixed grid over
the whole band (``sawblade.sweep.sweep_points``: no single study path
moves both guides, so ``sweep_study`` with ``guide.0.at`` does not apply);
the share of each mode's ``int |w|^2`` that lies in the cutting span; the
first frequency of single simply supported spans of lengths s and (2 - s)/2
for comparison.

Figures (``main(out_dir)``): ``fig3_17_cutting_span_length.png``: tracked
frequencies against s, coloured by the share in the cutting span (red:
cutting span, blue: the outer spans), with the single-span first
frequencies (grey: solid for length s, dashed for (2 - s)/2).

What to look for. At s = 0.6 m the outer spans (0.7 m each) carry the
lowest modes, in nearly degenerate pairs (both outer spans moving, in and
out of phase: 76.3/76.5 Hz bending, 83.0/83.2 Hz twisting), and the cutting
span's first mode is at 91.6 Hz, 3.8 % above a single 0.6 m span; at
s = 1.0 m the cutting span's bending and twisting modes are the lowest
(53.7 and 58.4 Hz; single span 52.6 Hz) and the outer (0.5 m) pairs follow
at 106-117 Hz; there the cutting span's second bending mode (two half waves
of 0.5 m) has the outer spans' frequency, and the 106.3 Hz mode is shared
half and half between the cutting span and the outer ones. Near s = 2/3 m one member of each outer pair crosses the
cutting-span mode while the other veers away from it, swapping character
along the branch (the colour changes).

Steel blade 250 mm x 1.5 mm, 2 m wheel to wheel, R0 = 37.5 kN,
roll tensioned to 20 kN/m, 45 m/s, hanging counterweight (eta = 1),
guides modelled as line constraints, 40 x 8 terms.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import sawblade as sb
from sawblade.plate import PlateSystem
from sawblade.sweep import sweep_points

LENGTH = 2.0                       # wheel to wheel [m]
WIDTH, THICKNESS = 0.25, 1.5e-3
OPERATION = sb.Operation(tension=37.5e3, speed=45.0, eta=1.0)
STRESS = sb.Stress(tensioning=20e3)
SPANS = (0.6, 1.0)                 # cutting-span lengths [m]
MODES = 8
LOCALISED = 0.9                    # share of |w|^2 above which a mode belongs to a span


def guides(cutting_span):
    """Guide positions [m] for a cutting span centred between the wheels."""
    return (0.5 * (LENGTH - cutting_span), 0.5 * (LENGTH + cutting_span))


def model(cutting_span, terms=(40, 8)):
    """The 2 m blade held by two line guides around a cutting span of the given length [m]."""
    blade = sb.Blade(model="plate", span=LENGTH, width=WIDTH, thickness=THICKNESS)
    held = [sb.Guide(at, name=f"guide[{k}]") for k, at in enumerate(guides(cutting_span))]
    return PlateSystem(blade, OPERATION, discretisation=sb.Discretisation("polynomial", terms), guides=held,
                       stress=STRESS)


def single_span(span, terms=(16, 8)):
    """One simply supported span of the given length [m], same blade and operation."""
    blade = sb.Blade(model="plate", span=span, width=WIDTH, thickness=THICKNESS)
    return PlateSystem(blade, OPERATION, discretisation=sb.Discretisation("polynomial", terms), stress=STRESS)


def band_grid(nx=201, ny=5):
    """Points over the whole band, ``(x, points)`` [m]."""
    x, y = np.linspace(0.0, LENGTH, nx), np.linspace(0.0, WIDTH, ny)
    gx, gy = np.meshgrid(x, y, indexing="ij")
    return x, np.column_stack([gx.ravel(), gy.ravel()])


def cutting_share(shapes, x, cutting_span, ny):
    """Share of ``sum |w|^2`` over grid points inside the cutting span, per mode."""
    energy = (np.abs(shapes) ** 2).reshape(x.size, ny, -1).sum(axis=1)
    x1, x2 = guides(cutting_span)
    inside = (x > x1) & (x < x2)
    return energy[inside].sum(axis=0) / energy.sum(axis=0)


def main(out_dir=None, points=17, terms=(40, 8)):
    """Tracked frequencies against the cutting-span length.

    Parameters
    ----------
    out_dir : path, optional
        Where to write the figure (none if omitted).
    points : int
        Cutting-span lengths from 0.6 to 1.0 m.
    terms : (int, int)
        Terms along the whole band and across it.

    Returns
    -------
    dict
        ``spans_m``; ``frequencies_hz`` (tracked, per length, first 8 at 0.6 m);
        ``sorted_hz`` (``{"0.6 m": first 6, "1 m": first 6}``, sorted, so
        independent of tracking); ``cutting_share`` (per length and tracked
        mode); ``lowest_cutting_hz`` and ``lowest_outer_hz`` (per end length:
        the lowest mode with more than 90 % / less than 10 % of |w|^2 in the
        cutting span); ``single_span_hz`` (per end length: first frequency of a
        single span of length s and of (2 - s)/2).
    """
    spans = np.linspace(*SPANS, points)
    x, pts = band_grid()
    ny = pts.shape[0] // x.size
    shares, solved = {}, {}

    def solve(s):
        m = model(float(s), terms)
        modes = m.modes(MODES + 4)
        shapes = m.shape_functions(pts) @ modes.vectors
        solved[float(s)] = (modes.eigenvalues, cutting_share(shapes, x, float(s), ny))
        return modes.eigenvalues, shapes

    tracked = sweep_points(solve, spans, MODES, "cutting span")
    for s, lam in zip(spans, tracked):
        all_lam, share = solved[float(s)]
        order = [int(np.argmin(np.abs(all_lam - value))) for value in lam]
        shares[float(s)] = share[order]
    result = {
        "spans_m": spans.tolist(),
        "frequencies_hz": (tracked.imag / (2 * np.pi)).tolist(),
        "cutting_share": [shares[float(s)].tolist() for s in spans],
        "sorted_hz": {}, "lowest_cutting_hz": {}, "lowest_outer_hz": {}, "single_span_hz": {},
    }
    for s in SPANS:
        if float(s) not in solved:
            solve(s)
        lam, share = solved[float(s)]
        f = lam.imag / (2 * np.pi)
        key = f"{s:g} m"
        result["sorted_hz"][key] = np.sort(f)[:6].tolist()
        result["lowest_cutting_hz"][key] = float(f[share > LOCALISED].min())
        result["lowest_outer_hz"][key] = float(f[share < 1.0 - LOCALISED].min())
        result["single_span_hz"][key] = {
            "cutting": float(single_span(s).modes(1).frequencies_hz[0]),
            "outer": float(single_span(0.5 * (LENGTH - s)).modes(1).frequencies_hz[0]),
        }
    if out_dir is not None:
        fine = np.linspace(*SPANS, 9)
        reference = {name: [single_span(length).modes(1).frequencies_hz[0] for length in lengths]
                     for name, lengths in (("cutting", fine), ("outer", 0.5 * (LENGTH - fine)))}
        _plot(Path(out_dir), spans, tracked, shares, fine, reference)
    return result


def _plot(out, spans, tracked, shares, fine, reference):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    from sawblade import plots

    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7.5, 5))
    f = tracked.imag / (2 * np.pi)
    share = np.array([shares[float(s)] for s in spans])
    for k in range(f.shape[1]):
        segments = np.stack([np.column_stack([spans[:-1], f[:-1, k]]), np.column_stack([spans[1:], f[1:, k]])], 1)
        lines = LineCollection(segments, cmap="coolwarm", norm=plt.Normalize(0.0, 1.0), lw=2.2)
        lines.set_array(0.5 * (share[:-1, k] + share[1:, k]))
        ax.add_collection(lines)
    ax.plot(fine, reference["cutting"], color="grey", lw=0.9, label="single span, length s")
    ax.plot(fine, reference["outer"], "--", color="grey", lw=0.9, label="single span, length (2 - s)/2")
    ax.autoscale()
    fig.colorbar(lines, ax=ax, label="share of |w|^2 in the cutting span")
    ax.set_xlabel("cutting-span length s [m]")
    ax.set_ylabel("frequency [Hz]")
    ax.set_title(f"2 m blade, guides at 1 -+ s/2, {OPERATION.speed:g} m/s", fontsize="medium")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", loc="upper right")
    fig.tight_layout()
    plots.save(fig, out / "fig3_17_cutting_span_length.png")


if __name__ == "__main__":
    sb.limit_blas_threads()  # one BLAS thread (SAWBLADE_BLAS_THREADS), as the sawblade command
    import pprint

    pprint.pprint(main("figures"))
