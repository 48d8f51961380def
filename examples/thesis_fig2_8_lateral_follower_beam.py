"""Flutter of an untensioned beam under a distributed lateral follower load (thesis figures 2.8-2.9).

Physics. A stationary pinned-pinned beam without tension (R0 = 0, so only the
bending stiffness E I holds it) carries, over its whole length, the lateral
component -k_f w_x of a follower (friction or cutting) load of k_f [N/m]:

    rho A w_tt + E I w_xxxx + k_f w_x = 0.

The load does no work in a conservative way: its stiffness matrix
k_f int phi_m phi_n' is not symmetric (circulatory). As k_f grows the first
frequency rises (the load stiffens mode 1) while the second falls, until the
two meet and leave the imaginary axis as a complex pair, one growing:
flutter. Non-dimensionally the onset is k_f l^3 / (E I) = 343.36 (a finite
difference model of the same equation, written independently, puts it
between 343.3 and 343.5).

What is computed. Figure 2.8: the first four eigenvalues against k_f up to
beyond the onset, with 6 sines (the thesis used 6 and 10) and with 20
polynomials. The flutter onset, by bisection on the growth rate, for several
numbers of terms of each basis. Figure 2.9: the (real) mode shapes of modes 1
and 2 as k_f approaches the onset, and their correlation (MAC).

What to look for. Mode 1 stiffens, mode 2 softens, they coalesce at the onset
and their shapes become the same (MAC -> 1). The polynomial onset is
converged to rounding by 16 terms; the sines converge algebraically (5e-5
off at 10 terms, 4e-8 at 40).

Steel band, span 0.8 m, 30 mm x 0.9 mm, R0 = 0 (the thesis removed the
tension here), stationary.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import sawblade as sb

BLADE = sb.Blade(model="beam", span=0.8, width=0.03, thickness=0.9e-3)
OPERATION = sb.Operation(tension=0.0, speed=0.0)
LOAD = sb.Load("follower", 0.0, components="lateral")
KEY = "load.0.value"
ONSET_TERMS = {"polynomial": (8, 16, 24), "sine": (10, 20, 40)}
FRACTIONS = (0.0, 0.5, 0.9, 0.99, 0.999)  # of the onset, for the mode shapes


def model(basis="polynomial", terms=20):
    """The beam with a whole-span lateral follower load of (initially) zero."""
    return sb.build_model(BLADE, OPERATION, loads=[LOAD], discretisation=sb.Discretisation(basis, terms))


def flutter_onset(m, high=2000.0, points=41, rtol=1e-12):
    """The lowest k_f [N/m] at which a mode of ``m`` grows, by bracketing then bisection."""
    return sb.instability_onset(m, KEY, 0.0, high, points, count=4, rtol=rtol)[0]


def mac(a, b):
    """Modal assurance criterion of two sampled shapes (1: the same shape)."""
    return float(abs(np.vdot(a, b)) ** 2 / (np.vdot(a, a).real * np.vdot(b, b).real))


def main(out_dir=None, points=61):
    """Eigenvalues against k_f, the converged flutter onset and the coalescing modes.

    Returns
    -------
    dict
        ``flutter_onset_N_m[basis][terms]``; ``flutter_onset`` (20 polynomials),
        ``flutter_onset_dimensionless`` (k_f l^3 / E I); ``onset_convergence``
        (relative difference of the two largest polynomial term counts);
        ``mode1_stiffening`` (f_1 just below onset / f_1 at rest);
        ``mode2_softening`` (f_2 the same); ``mac_modes_1_2`` per fraction of the onset.
    """
    onsets = {basis: {t: flutter_onset(model(basis, t)) for t in terms} for basis, terms in ONSET_TERMS.items()}
    reference = model("polynomial", 20)
    onset = flutter_onset(reference)
    largest = ONSET_TERMS["polynomial"][-2:]
    converged = abs(onsets["polynomial"][largest[1]] - onsets["polynomial"][largest[0]]) / onset

    rest = reference.modes(4, **{KEY: 0.0})
    near = reference.modes(4, **{KEY: FRACTIONS[-1] * onset})
    x = np.linspace(0.0, BLADE.span, 201)
    shapes, macs = {}, {}
    for fraction in FRACTIONS:
        modes = reference.modes(2, **{KEY: fraction * onset})
        w = modes.shapes(x).real
        shapes[fraction] = (w, modes.frequencies_hz)
        macs[fraction] = mac(w[:, 0], w[:, 1])

    result = {
        "flutter_onset_N_m": onsets,
        "flutter_onset": onset,
        "flutter_onset_dimensionless": onset * BLADE.span**3 / BLADE.bending_stiffness,
        "onset_convergence": converged,
        "mode1_stiffening": float(near.frequencies_hz[0] / rest.frequencies_hz[0]),
        "mode2_softening": float(near.frequencies_hz[1] / rest.frequencies_hz[1]),
        "mac_modes_1_2": macs,
    }
    if out_dir is not None:
        load = np.linspace(0.0, 1.25 * onset, points)
        sweeps = {"6 sines": model("sine", 6).sweep(KEY, load, 4),
                  "20 polynomials": reference.sweep(KEY, load, 4)}
        _plot(Path(out_dir), sweeps, onset, x, shapes)
    return result


def _plot(out, sweeps, onset, x, shapes):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sawblade import plots

    out.mkdir(parents=True, exist_ok=True)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6.5), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    for (label, ds), style in zip(sweeps.items(), (("--", 1.0), ("-", 1.6))):
        kf = ds[KEY].values
        for k in range(ds.sizes["mode"]):
            colour = f"C{k}"
            top.plot(kf, ds["frequency"].values[:, k], style[0], color=colour, lw=style[1])
            bottom.plot(kf, ds["growth_rate"].values[:, k], style[0], color=colour, lw=style[1])
        top.plot([], [], style[0], color="k", lw=style[1], label=label)
    for ax in (top, bottom):
        ax.axvline(onset, color="grey", lw=0.8, ls=":")
        ax.grid(True, alpha=0.3)
    top.set_ylabel("frequency Im(lambda) [rad/s]")
    bottom.set_ylabel("growth rate Re(lambda) [1/s]")
    bottom.set_xlabel("follower load k_f [N/m]")
    top.legend(fontsize="small")
    top.set_title(f"Untensioned beam, lateral follower load: flutter at k_f = {onset:.2f} N/m", fontsize="medium")
    fig.tight_layout()
    plots.save(fig, out / "fig2_8_lateral_follower_beam.png")

    fig, axes = plt.subplots(len(shapes), 1, figsize=(7, 1.5 * len(shapes) + 0.8), sharex=True)
    for ax, (fraction, (w, f)) in zip(axes, shapes.items()):
        ax.plot(x, w[:, 0], label=f"mode 1 ({f[0]:.2f} Hz)")
        ax.plot(x, w[:, 1], "--", label=f"mode 2 ({f[1]:.2f} Hz)")
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_ylabel(f"k_f = {fraction:g} k_cr", fontsize="small")
        ax.legend(fontsize="x-small", loc="lower left")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("x [m]")
    fig.suptitle("Modes 1 and 2 coalesce as the follower load nears flutter", fontsize="medium")
    fig.tight_layout()
    plots.save(fig, out / "fig2_9_coalescing_modes.png")


if __name__ == "__main__":
    sb.limit_blas_threads()  # one BLAS thread (SAWBLADE_BLAS_THREADS), as the sawblade command
    import pprint

    pprint.pprint(main("figures"))
