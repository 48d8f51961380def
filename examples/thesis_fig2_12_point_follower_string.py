"""A point follower (cutting) load at mid-span of a moving string (thesis figure 2.12).

Physics. A follower force k_f [N] acts at x_d = l/2 of a string on fixed
wheels (eta = 0, xi = 1). Its lateral part -k_f w_x(x_d) is circulatory; at
mid-span it acts on the mean of the two one-sided slopes, which vanishes for
the symmetric (tent-shaped) static deflection, so alone it leaves the
critical speed at a and mostly damps the modes of the moving band. Its
in-line part is reacted at the drive wheel: with xi = 1 the downstream half
keeps R0 while the upstream half carries R0 - k_f. A string diverges when its
least-tensioned part reaches its own wave speed, so

    c_cr = sqrt((R0 - k_f) / (rho A)) = a sqrt(1 - k_f / R0),

which halves the critical speed for k_f = 3/4 R0, the value used here (the
thesis's "kf = ... R0" is garbled; it reports the critical speed halved).

What is computed. The first five eigenvalues from rest to just below the
critical speed with and without the follower (40 spectral-element terms, a breakpoint at x_d,
and 40 sines for comparison), and the critical speeds from
``model.critical_speed()``.

What to look for. The bare string's frequencies fall to zero together at a;
with the follower every frequency is lower (the upstream half is slack) and
they all reach zero at a/2, where the stiffness turns singular; just above it
every mode grows (with the lateral part present the growth is oscillatory,
so sawblade classes it as flutter). The third frequency of the
loaded band at rest is 2 pi a / l, the one frequency at which both halves
(wave speeds a/2 and a) hold whole half-waves, so it coincides with the bare
band's second, and at low speeds that mode is the one the follower hardly
damps (the thesis: every mode but the third is markedly affected). The
lateral part damps the other loaded modes below the critical speed.

Steel band, span 0.8 m, 30 mm x 0.9 mm, R0 = 300 N, eta = 0, xi = 1,
k_f = 225 N.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

import sawblade as sb

BLADE = sb.Blade(model="string", span=0.8, width=0.03, thickness=0.9e-3)
OPERATION = sb.Operation(tension=300.0, eta=0.0, xi=1.0)
FOLLOWER = 0.75 * OPERATION.tension  # N
POSITION = 0.5 * BLADE.span
MODES = 5


def wave_speed():
    """a = sqrt(R0 / (rho A)) [m/s]."""
    return math.sqrt(OPERATION.tension / BLADE.mass_per_length)


def model(follower=FOLLOWER, basis="polynomial", terms=40):
    """The string with a point follower load (both components) at mid-span."""
    load = sb.Load("follower", follower, at=POSITION, components="both")
    return sb.build_model(BLADE, OPERATION, loads=[load], discretisation=sb.Discretisation(basis, terms))


def main(out_dir=None, points=41):
    """Frequencies against speed with and without the follower, and the critical speeds.

    Returns
    -------
    dict
        ``critical_speed_bare_m_s``, ``critical_speed_follower_m_s`` (polynomial
        basis), ``critical_speed_follower_sine_m_s`` (40 sines),
        ``analytic_critical_speed_follower_m_s`` (a sqrt(1 - k_f/R0)),
        ``critical_speed_ratio``, ``stationary_frequency_ratio`` (per mode, with
        over without), ``max_growth_rate_below_critical`` (1/s, loaded band,
        0 to c_cr), ``max_growth_rate_moving`` (the same without c = 0: negative,
        the modes are damped), ``unstable_above_critical`` (modes grow at
        1.01 c_cr).
    """
    a = wave_speed()
    bare = model(follower=0.0)
    loaded = model()
    c_bare = bare.critical_speed()
    c_loaded = loaded.critical_speed()
    c_sine = model(basis="sine").critical_speed()
    analytic = a * math.sqrt(1.0 - FOLLOWER / OPERATION.tension)

    # Each band up to just below its own critical speed: beyond it the upstream
    # half is supercritical and the linear model is outside its range.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # near-singular stiffness close to c_cr
        with_load = loaded.sweep("speed", np.linspace(0.0, c_loaded, points)[:-1], MODES)
        without = bare.sweep("speed", np.linspace(0.0, c_bare, points)[:-1], MODES)
        above = loaded.modes(MODES, speed=1.01 * c_loaded)
    growth = with_load["growth_rate"].values
    rest_loaded = loaded.modes(MODES, speed=0.0).frequencies_hz
    rest_bare = bare.modes(MODES, speed=0.0).frequencies_hz
    result = {
        "wave_speed_m_s": a,
        "critical_speed_bare_m_s": float(c_bare),
        "critical_speed_follower_m_s": float(c_loaded),
        "critical_speed_follower_sine_m_s": float(c_sine),
        "analytic_critical_speed_follower_m_s": analytic,
        "critical_speed_ratio": float(c_loaded / c_bare),
        "stationary_frequency_ratio": (rest_loaded / rest_bare).tolist(),
        "max_growth_rate_below_critical": float(growth.max()),
        "max_growth_rate_moving": float(growth[1:].max()),
        "unstable_above_critical": bool(not above.stable),
    }
    if out_dir is not None:
        _plot(Path(out_dir), with_load, without, c_bare, c_loaded)
    return result


def _plot(out, with_load, without, c_bare, c_loaded):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sawblade import plots

    out.mkdir(parents=True, exist_ok=True)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6.5), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    for ds, style, label in ((without, ":", "no follower"), (with_load, "-", f"follower k_f = {FOLLOWER:g} N")):
        c = ds["speed"].values
        for k in range(ds.sizes["mode"]):
            top.plot(c, ds["frequency_hz"].values[:, k], style, color=f"C{k}", lw=1.4)
            bottom.plot(c, ds["growth_rate"].values[:, k], style, color=f"C{k}", lw=1.2)
        top.plot([], [], style, color="k", label=label)
    for ax in (top, bottom):
        ax.axvline(c_loaded, color="tab:red", lw=0.8, ls="--")
        ax.axvline(c_bare, color="grey", lw=0.8, ls="--")
        ax.grid(True, alpha=0.3)
    top.set_ylabel("frequency [Hz]")
    bottom.set_ylabel("growth rate [1/s]")
    bottom.set_xlabel("translational speed c [m/s]")
    top.legend(fontsize="small")
    top.set_title(f"Point follower at mid-span: critical speed {c_bare:.2f} -> {c_loaded:.2f} m/s (dashed)",
                  fontsize="medium")
    fig.tight_layout()
    plots.save(fig, out / "fig2_12_point_follower_string.png")


if __name__ == "__main__":
    sb.limit_blas_threads()  # one BLAS thread (SAWBLADE_BLAS_THREADS), as the sawblade command
    import pprint

    pprint.pprint(main("figures"))
