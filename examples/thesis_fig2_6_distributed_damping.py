"""Frequencies and damping ratios of a string with distributed viscous damping (thesis figure 2.6).

Physics. A uniform viscous damping k_d [N s/m^2] acts along the whole span of
a string (fixed wheels, eta = 0), at rest and moving at c = 20 m/s. Putting
w = exp(lambda t + mu x) into rho A (w_tt + 2 c w_xt + c^2 w_xx) + k_d w_t
- R w_xx = 0 and asking for the two wavenumbers to differ by 2 pi i n / l
(so that w vanishes at both ends) gives the exact eigenvalues

    R rho A lambda^2 + (R - rho A c^2) k_d lambda + (n pi / l)^2 (R - rho A c^2)^2 = 0,

so |lambda_n| = n pi (a^2 - c^2) / (a l) as without damping, and the damping
ratio zeta_n = k_d l / (2 n pi sqrt(R rho A)) is the same at every speed.
(It reduces to lambda = -k_d / (2 rho A) +- i ... at rest.)

What is computed. The first four eigenvalues against k_d from 0 to 50 N s/m^2
(mode 1 reaches zeta = 0.8) with 10 sines and 10 polynomials (the thesis used
10 terms), and with sawblade's default 40-term polynomial model, each against
the closed form above.

What to look for. At rest the damping is proportional to the mass, so both
bases are as good damped as undamped (the sines exactly). On the moving band
both 10-term models make eigenvalue errors of a few 1e-3 (mostly in the
fourth mode); the sines get the damping ratios closer (2e-4 against 5e-3),
where the thesis saw neither basis superior. 40 polynomials are exact to
rounding. The damping ratio does not change with speed, the frequencies fall
with it.

Steel band, span 0.8 m, 30 mm x 0.9 mm, R = 300 N, eta = 0.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import sawblade as sb

BLADE = sb.Blade(model="string", span=0.8, width=0.03, thickness=0.9e-3)
TENSION = 300.0
SPEEDS = (0.0, 20.0)
HIGHEST_DAMPING = 50.0  # N s/m^2
MODES = 4
CASES = (("sine", 10), ("polynomial", 10), ("polynomial", 40))


def exact_eigenvalues(damping, speed, count=MODES):
    """Closed-form eigenvalues of the uniformly damped moving string [1/s], shape (len(damping), count)."""
    rho_a, R, l = BLADE.mass_per_length, TENSION, BLADE.span
    kd = np.asarray(damping, dtype=float)[:, None]
    n = np.arange(1, count + 1)[None, :]
    stiffness = R - rho_a * speed**2
    root = np.sqrt(4.0 * R * rho_a * (n * math.pi / l) ** 2 - kd**2 + 0j)
    return stiffness / (2.0 * R * rho_a) * (-kd + 1j * root)


def main(out_dir=None, points=26):
    """Damping sweeps at rest and at 20 m/s for each basis.

    Returns
    -------
    dict
        ``max_relative_error[speed][basis-terms]``: largest ``|lambda - exact| / |exact|``
        over the first four modes and all k_d; ``max_damping_ratio_error[...]``: the
        same for the damping ratios (absolute); ``damping_ratio_mode1_at_max``: zeta_1 at
        the highest k_d per speed (40-term model), equal at both speeds.
    """
    damping = np.linspace(0.0, HIGHEST_DAMPING, points)
    errors, zeta_errors, zeta1, results = {}, {}, {}, {}
    for speed in SPEEDS:
        key = f"{speed:g} m/s"
        errors[key], zeta_errors[key] = {}, {}
        exact = exact_eigenvalues(damping, speed)
        exact_zeta = -exact.real / np.abs(exact)
        operation = sb.Operation(tension=TENSION, speed=speed, eta=0.0)
        for basis, terms in CASES:
            name = f"{basis}-{terms}"
            model = sb.build_model(BLADE, operation, loads=[sb.Load("damper", 0.0)],
                                   discretisation=sb.Discretisation(basis, terms))
            lam = np.array([model.modes(MODES, **{"load.0.value": kd}).eigenvalues for kd in damping])
            results[(key, name)] = lam
            errors[key][name] = float(np.max(np.abs(lam - exact) / np.abs(exact)))
            zeta = -lam.real / np.abs(lam)
            zeta_errors[key][name] = float(np.max(np.abs(zeta - exact_zeta)))
            if name == "polynomial-40":
                zeta1[key] = float(zeta[-1, 0])
        results[(key, "exact")] = exact

    if out_dir is not None:
        _plot(Path(out_dir), damping, results)
    return {"max_relative_error": errors, "max_damping_ratio_error": zeta_errors,
            "damping_ratio_mode1_at_max": zeta1,
            "exact_damping_ratio_mode1_at_max": HIGHEST_DAMPING * BLADE.span
            / (2.0 * math.pi * math.sqrt(TENSION * BLADE.mass_per_length))}


def _plot(out, damping, results):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sawblade import plots

    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    styles = {"sine-10": ("tab:red", "o", "10 sines"), "polynomial-10": ("tab:blue", "s", "10 polynomials"),
              "polynomial-40": ("tab:green", ".", "40 polynomials (default)")}
    for col, speed in enumerate(SPEEDS):
        key = f"{speed:g} m/s"
        top, bottom = axes[0, col], axes[1, col]
        exact = results[(key, "exact")]
        top.plot(damping, exact.imag / (2 * math.pi), "k-", lw=1)
        bottom.plot(damping, -exact.real / np.abs(exact), "k-", lw=1)
        top.plot([], [], "k-", label="exact")
        for name, (colour, marker, label) in styles.items():
            lam = results[(key, name)]
            top.plot(damping, lam.imag / (2 * math.pi), marker, color=colour, ms=3.5, mfc="none")
            bottom.plot(damping, -lam.real / np.abs(lam), marker, color=colour, ms=3.5, mfc="none")
            top.plot([], [], marker, color=colour, mfc="none", label=label)
        top.set_title(f"({'ab'[col]}) {'stationary' if speed == 0 else 'translating'} string, c = {key}",
                      fontsize="medium")
        bottom.set_xlabel("damping coefficient k_d [N s/m^2]")
        for ax in (top, bottom):
            ax.grid(True, alpha=0.3)
    axes[0, 0].set_ylabel("damped frequency [Hz]")
    axes[1, 0].set_ylabel("damping ratio")
    axes[0, 0].legend(fontsize="small")
    fig.suptitle(f"Distributed viscous damping on a string, first {MODES} modes")
    fig.tight_layout()
    plots.save(fig, out / "fig2_6_distributed_damping.png")


if __name__ == "__main__":
    sb.limit_blas_threads()  # one BLAS thread (SAWBLADE_BLAS_THREADS), as the sawblade command
    import pprint

    pprint.pprint(main("figures"))
