"""Spurious flutter of a truncated string model beyond the critical speed (thesis figure 2.5).

Physics. The exact translating string (fixed wheels, eta = 0) loses all its
stiffness at once at the critical speed c = a = sqrt(R / (rho A)): the
stiffness matrix is (R - rho A c^2) K0, so above a it is negative definite
and the band diverges. A truncated Ritz model with an even number of terms
does not: its negative definite stiffness is gyroscopically stabilised by the
Coriolis matrix 2 rho A c G just above a, and the model then loses stability
at a higher speed by flutter (a pair of complex eigenvalues with positive real
parts), which is wrong for an unloaded string. (With an odd number of terms
the skew G is singular, so one mode still diverges at a, and the flutter
follows at higher speeds.)

What is computed. Frequencies and growth rates from rest to 1.5 a for a few
numbers of terms of each basis, and, for each, the lowest speed at which any
mode flutters, located by bisection on the eigenvalues.

What to look for. No instability of any kind below a; above it, the onset of
the apparent flutter moves down towards a as terms are added (roughly like
1/N for the sines, faster for the polynomials), until, as the thesis says, the
model's instability is again the divergence at the critical speed. Beyond a
the linear model is outside its range anyway (Mote 1966).

Steel band, span 0.8 m, 30 mm x 0.9 mm, R = 300 N, eta = 0.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

import sawblade as sb
from sawblade.modes import STABLE

BLADE = sb.Blade(model="string", span=0.8, width=0.03, thickness=0.9e-3)
OPERATION = sb.Operation(tension=300.0, eta=0.0)
TERMS = (4, 8, 16, 32)
BASES = ("sine", "polynomial")
HIGHEST = 1.5  # top of the speed range, in units of a


def wave_speed():
    """a = sqrt(R / (rho A)) [m/s]."""
    return math.sqrt(OPERATION.tension / BLADE.mass_per_length)


def flutter_onset(model, low, high, points=60, rtol=1e-9):
    """Lowest speed in ``[low, high]`` at which a mode of ``model`` flutters [m/s], or None."""
    return sb.instability_onset(model, "speed", low, high, points, kind="flutter", rtol=rtol)[0]


def main(out_dir=None, points=61):
    """Locate the spurious flutter onset for each basis and number of terms.

    Parameters
    ----------
    out_dir : path, optional
        Where to write ``fig2_5_spurious_flutter.png`` and ``fig2_5_flutter_onset.png``.
    points : int
        Speeds from 0 to 1.5 a for the curves (and for bracketing the onset).

    Returns
    -------
    dict
        ``wave_speed_m_s``; ``flutter_onset_over_a[basis][terms]`` (None where
        none up to 1.5 a); ``stable_below_a[basis][terms]`` (no mode grows at
        any sampled speed below a).
    """
    a = wave_speed()
    speeds = np.linspace(0.0, HIGHEST * a, points)
    speeds = speeds[~np.isclose(speeds, a, rtol=1e-9)]  # K = 0 exactly at a
    onset, stable_below, curves = {}, {}, {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # near-singular K close to c = a
        for basis in BASES:
            onset[basis], stable_below[basis] = {}, {}
            for terms in TERMS:
                model = sb.build_model(BLADE, OPERATION, discretisation=sb.Discretisation(basis, terms))
                below = speeds[speeds < a]
                stable_below[basis][terms] = all(np.all(model.modes(speed=c).stability == STABLE) for c in below)
                found = flutter_onset(model, 1.0001 * a, HIGHEST * a, points)
                onset[basis][terms] = None if found is None else found / a
                if out_dir is not None and terms in (4, 16):
                    every = [model.modes(speed=c).eigenvalues for c in speeds]
                    lowest = np.array([lam[:4] for lam in every])
                    largest = np.array([lam.real.max() for lam in every])
                    curves[(basis, terms)] = (lowest, largest)

    if out_dir is not None:
        _plot(Path(out_dir), speeds, curves, onset, a)
    return {"wave_speed_m_s": a, "flutter_onset_over_a": onset, "stable_below_a": stable_below}


def _plot(out, speeds, curves, onset, a):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sawblade import plots

    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    styles = {4: "tab:red", 16: "tab:blue"}
    for col, basis, title in zip((0, 1), BASES, ("(a) sinusoidal basis", "(b) polynomial basis")):
        top, bottom = axes[0, col], axes[1, col]
        for (b, terms), (lam, largest) in curves.items():
            if b != basis:
                continue
            colour = styles[terms]
            top.plot(speeds, lam.imag / (2 * math.pi), ".", color=colour, ms=3)
            bottom.plot(speeds, largest, ".-", color=colour, ms=3, lw=0.8)
            top.plot([], [], ".", color=colour, label=f"{terms} terms")
            found = onset[basis][terms]
            if found is not None:
                for ax in (top, bottom):
                    ax.axvline(found * a, color=colour, lw=0.8, ls="--")
        for ax in (top, bottom):
            ax.axvline(a, color="k", lw=0.8, ls=":")
            ax.grid(True, alpha=0.3)
        top.set_title(title, fontsize="medium")
        top.legend(fontsize="small", title="dashed: flutter onset", title_fontsize="x-small")
        bottom.set_xlabel("translational speed c [m/s]")
    axes[0, 0].set_ylabel("frequency [Hz]")
    axes[1, 0].set_ylabel("largest growth rate [1/s]")
    fig.suptitle(f"Translating string beyond the critical speed a = {a:.2f} m/s (dotted): "
                 "first 4 frequencies, largest growth rate of all modes")
    fig.tight_layout()
    plots.save(fig, out / "fig2_5_spurious_flutter.png")

    fig, ax = plt.subplots(figsize=(6, 4))
    for basis, marker in zip(BASES, ("s--", "o-")):
        terms = [t for t in TERMS if onset[basis][t] is not None]
        ax.loglog(terms, [onset[basis][t] - 1.0 for t in terms], marker, label=basis)
    ax.set_xlabel("number of terms")
    ax.set_ylabel("flutter onset speed / a - 1")
    ax.set_title("Spurious flutter onset approaches the critical speed", fontsize="medium")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    plots.save(fig, out / "fig2_5_flutter_onset.png")


if __name__ == "__main__":
    sb.limit_blas_threads()  # one BLAS thread (SAWBLADE_BLAS_THREADS), as the sawblade command
    import pprint

    pprint.pprint(main("figures"))
