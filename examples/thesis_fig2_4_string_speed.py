"""Natural frequencies of a translating string against speed (thesis figure 2.4).

Physics. A string of tension R and mass per length rho A moving at speed c
between fixed supports (fixed wheels, eta = 0, so the tension does not grow
with speed) has the exact frequencies

    omega_n = n pi (a^2 - c^2) / (a l),      a = sqrt(R / (rho A)),

falling parabolically to zero at the critical speed c = a, where every mode
diverges at once. The Ritz model reproduces this only approximately: the
Coriolis coupling 2 rho A c G mixes the stationary modes, and a few trial
functions cannot represent the moving (complex, travelling) mode shapes.

What is computed. The first four frequencies from 0 to just below a for
sines and for polynomials with 4 and 8 terms, and for sawblade's default
(polynomial basis, 40 terms). Errors are measured against the exact curve
and normalised by each mode's stationary frequency n pi a / l, so that they
stay meaningful as omega_n(c) -> 0 at c = a.

What to look for. With 4 terms the third and fourth modes are far off at
speed (a model of N terms holds only N modes, and the highest ones are the
worst); doubling the terms brings the approximate curves onto the exact ones.
At rest the sines are exact (they are the stationary modes), the polynomials
are not. As in the thesis, the sines give the better upper modes for a given
number of terms (at 8 terms modes 3-4); the polynomials give the better
lowest modes once they have a few terms to spare (at 8 terms modes 1-2), and
sawblade's orthonormal Legendre basis (unlike the thesis's Gram-Schmidt
polynomials) keeps converging: at 40 terms it is exact to rounding.

Steel band, span 0.8 m, 30 mm x 0.9 mm, R = 300 N, eta = 0.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import sawblade as sb

BLADE = sb.Blade(model="string", span=0.8, width=0.03, thickness=0.9e-3)
OPERATION = sb.Operation(tension=300.0, eta=0.0)
MODES = 4
CASES = (("sine", 4), ("sine", 8), ("polynomial", 4), ("polynomial", 8), ("polynomial", 40))


def wave_speed(blade=BLADE, tension=OPERATION.tension):
    """a = sqrt(R / (rho A)) [m/s]."""
    return math.sqrt(tension / blade.mass_per_length)


def exact_frequencies(speeds, count=MODES, blade=BLADE, tension=OPERATION.tension):
    """omega_n = n pi (a^2 - c^2) / (a l) [rad/s], shape (len(speeds), count)."""
    a = wave_speed(blade, tension)
    n = np.arange(1, count + 1)
    c = np.asarray(speeds, dtype=float)[:, None]
    return n[None, :] * math.pi * (a**2 - c**2) / (a * blade.span)


def main(out_dir=None, points=41):
    """Compare Ritz and exact string frequencies from rest to just below critical.

    Parameters
    ----------
    out_dir : path, optional
        Where to write ``fig2_4_string_speed.png``.
    points : int
        Speeds from 0 to a (a itself excluded: K = 0 there).

    Returns
    -------
    dict
        ``wave_speed_m_s``; ``max_relative_error[basis-terms]`` over the first
        four modes and all speeds; ``max_relative_error_per_mode[...]`` (list,
        one per mode); ``max_relative_error_moving[...]`` over c > 0 only;
        ``critical_speed_m_s[...]`` from ``model.critical_speed()``.
    """
    a = wave_speed()
    speeds = np.linspace(0.0, a, points)[:-1]
    exact = exact_frequencies(speeds)
    stationary = exact[0]
    frequencies, errors, per_mode, moving, critical = {}, {}, {}, {}, {}
    for basis, terms in CASES:
        name = f"{basis}-{terms}"
        model = sb.build_model(BLADE, OPERATION, discretisation=sb.Discretisation(basis, terms))
        omega = np.array([model.modes(MODES, speed=c).frequencies_rad_s for c in speeds])
        err = np.abs(omega - exact) / stationary[None, :]
        frequencies[name] = omega
        errors[name] = float(err.max())
        per_mode[name] = err.max(axis=0).tolist()
        moving[name] = float(err[1:].max())
        critical[name] = float(model.critical_speed())

    if out_dir is not None:
        _plot(Path(out_dir), speeds, exact, frequencies, a)
    return {"wave_speed_m_s": a, "max_relative_error": errors, "max_relative_error_per_mode": per_mode,
            "max_relative_error_moving": moving, "critical_speed_m_s": critical}


def _plot(out, speeds, exact, frequencies, a):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sawblade import plots

    out.mkdir(parents=True, exist_ok=True)
    fine = np.linspace(0.0, a, 200)
    exact_fine = exact_frequencies(fine) / (2 * math.pi)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), sharey=True)
    styles = {4: ("tab:red", "o"), 8: ("tab:blue", "s"), 40: ("tab:green", ".")}
    for ax, basis, title in zip(axes, ("sine", "polynomial"), ("(a) sinusoidal basis", "(b) polynomial basis")):
        ax.plot(fine, exact_fine, "k-", lw=1.2)
        ax.plot([], [], "k-", label="exact")
        for name, omega in frequencies.items():
            b, terms = name.split("-")
            if b != basis:
                continue
            colour, marker = styles[int(terms)]
            ax.plot(speeds, omega / (2 * math.pi), marker, color=colour, ms=3.5, ls="none")
            ax.plot([], [], marker, color=colour, ls="none", label=f"{terms} terms")
        ax.axvline(a, color="grey", lw=0.8, ls=":")
        ax.set_xlabel("translational speed c [m/s]")
        ax.set_title(title, fontsize="medium")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    axes[0].set_ylabel("frequency [Hz]")
    fig.suptitle(f"Translating string, first {MODES} modes (a = {a:.2f} m/s)")
    fig.tight_layout()
    plots.save(fig, out / "fig2_4_string_speed.png")


if __name__ == "__main__":
    sb.limit_blas_threads()  # one BLAS thread (SAWBLADE_BLAS_THREADS), as the sawblade command
    import pprint

    pprint.pprint(main("figures"))
