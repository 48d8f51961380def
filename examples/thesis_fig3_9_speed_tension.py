"""Frequencies and growth rates of the wide blade against speed, strain and roll tensioning (thesis chapter 3).

The file keeps its old name; the thesis's own figure 3.9 is the change of the eigenvalues' imaginary
parts with a full-span cutting load (examples/thesis_fig3_15_cutting_load.py and the cutting case of
examples/thesis_fig3_modes.py). Speed, strain and tensioning are the thesis's section 3.2 (its figures 3.3
and 3.4: the end loads of tensioning, crown and tilt, and a linear stress variation across the width);
no thesis figure holds this example's speed sweeps.

Physics. The moving plate's stiffness is ``K = K_bending + (R0 / b) K_slope
+ T K_tensioning + (eta - 1) rho h c^2 K_slope`` (T the roll-tensioning
magnitude). With fixed wheels (eta = 0) speed takes tension away: every
frequency falls and the first mode reaches zero at the divergence speed,
where ``K`` turns singular (the Coriolis term cannot act at zero
frequency). For the bare, uniformly strained plate the speed follows from
the stationary untensioned plate: with omega_0 its lowest (Levy, m = 1)
frequency,

    c_cr^2 = R0 / (b rho h) + (omega_0 l / pi)^2,

a little above the string's wave speed sqrt(R0 / (rho b h)) because of the
bending stiffness. Beyond it the modes go through the complicated pattern of
a gyroscopic system with indefinite stiffness: divergence of several modes,
gyroscopic re-stabilisation and coupled-mode flutter. With a hanging
counterweight (eta = 1) the tension rises with speed exactly as fast as
speed takes it away: ``K`` does not depend on speed and the plate never
diverges (c_cr = inf), but the Coriolis coupling still lowers the
frequencies (the gyroscopic softening of a moving band). More strain raises
every frequency; roll tensioning (edges tighter, middle slacker, no net
force) raises mostly the twisting modes, whose motion is largest at the
edges.

What is computed. Speed sweeps from rest to 1.25 c_cr with eta = 0 and to
the same speed with eta = 1; the divergence speed from the model
(``critical_speed``, a generalised eigenproblem of ``K``), from the first
instability of the eigenvalues (``instability_onset`` over speed) and from
the Levy formula above with omega_0 from the same model at rest without
strain; strain sweeps (R0 = 10..75 kN) and roll-tensioning sweeps
(0..40 kN/m) at 45 m/s with eta = 1; the twisting and bending modes are told
apart by how much of |w|^2 is antisymmetric across the width.

Figures (``main(out_dir)``): ``fig3_9_speed.png`` (Campbell diagrams for
eta = 0 and eta = 1: frequency and growth rate against speed),
``fig3_9_root_loci.png`` (three rows: speed with eta = 0, strain, roll
tensioning; left the eigenvalues in the complex plane, Re against Im,
right the frequencies against the parameter).

What to look for. With eta = 0, frequencies fall with speed (by 7-16 % at
45 m/s) and the first reaches zero at c_cr = 113.2 m/s (the three estimates
agree to 1e-12), 0.3 % above the string's 112.9 m/s; the root loci of the
first pair run down the imaginary axis, meet at the origin and split along
the real axis. (At the onset ``instability_onset`` itself reports
"flutter": the other modes' eigenvalues carry rounding noise next to the
singular stiffness; ``onset_kind`` judges from the growing eigenvalue.)
With eta = 1 they fall only 5-7 % by 45 m/s and stay on the imaginary axis
at any speed. More strain raises every frequency. Roll tensioning of
40 kN/m lifts the first twisting mode by 5.2 % and leaves the first bending
mode where it was (-0.09 %): a self-equilibrated profile does no work on a
mode that is uniform across the width.

Steel blade between guides 0.8 m apart, 250 mm x 1.5 mm, R0 = 37.5 kN
(100 MPa), untensioned for the speed sweeps (so the Levy formula applies),
16 x 8 terms.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import sawblade as sb
from sawblade.plate import PlateSystem

BLADE = sb.Blade(model="plate", span=0.8, width=0.25, thickness=1.5e-3)
OPERATION = sb.Operation(tension=37.5e3, speed=0.0, eta=0.0)
SPEED = 45.0                        # m/s, for the strain and tensioning sweeps
TENSIONS = (10e3, 75e3)             # N
TENSIONINGS = (0.0, 40e3)           # N/m at the edges
MODES = 6


def model(terms=(16, 8), speed=0.0, eta=OPERATION.eta):
    """The untensioned plate; speed, eta, tension and stress.tensioning are affine parameters."""
    operation = sb.Operation(tension=OPERATION.tension, speed=speed, eta=eta)
    return PlateSystem(BLADE, operation, discretisation=sb.Discretisation("polynomial", terms))


def instability_kind(m, parameter, onset, step=1e-6):
    """What the fastest-growing mode does just past an onset: "divergence" (real) or "flutter".

    Judged a relative ``step`` beyond the onset, where the stiffness is no
    longer singular to rounding (at it, the eigenvalues of the other modes
    carry rounding noise in their real parts, which ``instability_onset``'s
    own classification can take for flutter).
    """
    lam = m.modes(None, **{parameter: onset * (1.0 + step)}).eigenvalues
    fastest = lam[np.argmax(lam.real)]
    return "divergence" if fastest.imag == 0.0 else "flutter"


def levy_critical_speed(m):
    """``sqrt(R0 / (b rho h) + (omega_0 l / pi)^2)`` [m/s], omega_0 the model's lowest frequency unstrained at rest."""
    omega0 = m.modes(1, speed=0.0, tension=0.0, **{"stress.tensioning": 0.0}).frequencies_rad_s[0]
    rho_h = BLADE.material.density * BLADE.thickness
    return math.sqrt(OPERATION.tension / (BLADE.width * rho_h) + (omega0 * BLADE.span / math.pi) ** 2)


def twisting_fraction(modes, nx=41, ny=21):
    """Share of each mode's ``int |w|^2`` antisymmetric about the centre line (1: pure twisting)."""
    x, y = np.linspace(0.0, BLADE.span, nx), np.linspace(0.0, BLADE.width, ny)
    gx, gy = np.meshgrid(x, y, indexing="ij")
    w = modes.shapes(np.column_stack([gx.ravel(), gy.ravel()])).reshape(nx, ny, -1)
    odd = 0.5 * (w - w[:, ::-1])
    return (np.abs(odd) ** 2).sum(axis=(0, 1)) / (np.abs(w) ** 2).sum(axis=(0, 1))


def first_of_each_family(m, **parameters):
    """Frequencies [Hz] of the lowest bending and the lowest twisting mode."""
    modes = m.modes(MODES, **parameters)
    twisting = twisting_fraction(modes) > 0.5
    return float(modes.frequencies_hz[~twisting][0]), float(modes.frequencies_hz[twisting][0])


def main(out_dir=None, points=61, terms=(16, 8)):
    """Divergence speed, frequencies against speed, strain and roll tensioning.

    Parameters
    ----------
    out_dir : path, optional
        Where to write the figures (none if omitted).
    points : int
        Points of each sweep.
    terms : (int, int)
        Terms along and across the band.

    Returns
    -------
    dict
        ``critical_speed_m_s`` (``model.critical_speed()``, eta = 0),
        ``levy_critical_speed_m_s``, ``onset_speed_m_s`` and ``onset_kind``
        (first instability of the eigenvalues, and what the fastest mode does
        just past it; ``onset_kind_reported`` is ``instability_onset``'s own
        verdict), ``string_wave_speed_m_s``,
        ``critical_speed_eta1_m_s`` (inf), ``critical_speed_tensioned_m_s``
        (with 20 kN/m roll tensioning, eta = 0), ``max_growth_below_critical``
        (largest growth rate of the eta = 0 sweep below c_cr, 1/s),
        ``frequencies_fall_with_speed`` (per eta, each of the 6 lowest
        frequencies decreasing from one sweep speed to the next below c_cr),
        ``frequency_ratio_45`` (per eta, f(45 m/s) / f(0) of the first 6 modes), ``max_growth_eta1`` (1/s, whole sweep),
        ``tension_frequencies_hz`` (first 6 at the lowest and highest strain),
        ``frequencies_rise_with_tension`` (each of the 6 lowest, from one
        strain to the next),
        ``bending_rise`` and ``twisting_rise`` (frequency of the lowest bending
        and lowest twisting mode at the highest tensioning over none, 45 m/s,
        eta = 1).
    """
    m = model(terms)
    critical = m.critical_speed()
    # 17 samples: no grid point falls on c_cr itself, where K is singular to rounding
    onset, reported = sb.instability_onset(m, "speed", 0.0, 1.5 * critical, samples=17, rtol=1e-12)
    speeds = np.linspace(0.0, 1.25 * critical, points)
    speeds = speeds[np.abs(speeds / critical - 1.0) > 1e-6]   # not c_cr itself: K singular to rounding
    sweeps = {eta: model(terms, eta=eta).sweep("speed", speeds, MODES) for eta in (0.0, 1.0)}
    below = speeds < critical
    falling, ratios = {}, {}
    for eta in sweeps:
        # the k-th lowest frequency at each speed (not the tracked curves, which may swap at a crossing
        # between sweep points): it falls with speed if every mode does
        f = np.array([m.modes(MODES, speed=c, eta=eta).frequencies_hz for c in speeds[below]])
        falling[eta] = bool(np.all(np.diff(f, axis=0) < 0.0))
        ratios[eta] = (m.modes(MODES, speed=SPEED, eta=eta).frequencies_hz / m.modes(MODES, speed=0.0).frequencies_hz)
    tensions = np.linspace(*TENSIONS, points)
    tensionings = np.linspace(*TENSIONINGS, points)
    at_speed = {"speed": SPEED, "eta": 1.0}
    running = model(terms, **at_speed)
    tension_ds = running.sweep("tension", tensions, MODES)
    tensioning_ds = running.sweep("stress.tensioning", tensionings, MODES)
    bare = first_of_each_family(m, **at_speed)
    tight = first_of_each_family(m, **at_speed, **{"stress.tensioning": TENSIONINGS[1]})
    result = {
        "critical_speed_m_s": critical,
        "levy_critical_speed_m_s": levy_critical_speed(m),
        "onset_speed_m_s": onset,
        "onset_kind": instability_kind(m, "speed", onset),
        "onset_kind_reported": reported,
        "string_wave_speed_m_s": math.sqrt(OPERATION.tension / BLADE.mass_per_length),
        "critical_speed_eta1_m_s": m.critical_speed(eta=1.0),
        "critical_speed_tensioned_m_s": m.critical_speed(**{"stress.tensioning": 20e3}),
        "max_growth_below_critical": float(sweeps[0.0]["growth_rate"].values[below].max()),
        "max_growth_eta1": float(sweeps[1.0]["growth_rate"].values.max()),
        "frequencies_fall_with_speed": {f"eta={eta:g}": v for eta, v in falling.items()},
        "frequency_ratio_45": {f"eta={eta:g}": r.tolist() for eta, r in ratios.items()},
        "tension_frequencies_hz": {f"{t:g} N": m.modes(MODES, tension=t, **at_speed).frequencies_hz.tolist()
                                   for t in TENSIONS},
        "frequencies_rise_with_tension": bool(np.all(np.diff(
            [running.modes(MODES, tension=t).frequencies_hz for t in tensions], axis=0) > 0.0)),
        "bending_hz": {"untensioned": bare[0], "tensioned": tight[0]},
        "twisting_hz": {"untensioned": bare[1], "tensioned": tight[1]},
        "bending_rise": tight[0] / bare[0],
        "twisting_rise": tight[1] / bare[1],
    }
    if out_dir is not None:
        _plot(Path(out_dir), sweeps, tension_ds, tensioning_ds, critical)
    return result


def _plot(out, sweeps, tension_ds, tensioning_ds, critical):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sawblade import plots

    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    for col, (eta, ds) in enumerate(sweeps.items()):
        c = ds["speed"].values
        for k in range(ds.sizes["mode"]):
            axes[0, col].plot(c, ds["frequency_hz"].values[:, k], color=f"C{k}", lw=1.3)
            axes[1, col].plot(c, ds["growth_rate"].values[:, k], color=f"C{k}", lw=1.1)
        for ax in axes[:, col]:
            ax.axvline(critical, color="grey", ls=":", lw=0.9)
            ax.grid(True, alpha=0.3)
        axes[0, col].set_title(f"eta = {eta:g}" + (" (fixed wheels)" if eta == 0 else " (counterweight)"),
                               fontsize="medium")
        axes[1, col].set_xlabel("speed c [m/s]")
    axes[0, 0].set_ylabel("frequency [Hz]")
    axes[1, 0].set_ylabel("growth rate [1/s]")
    fig.suptitle(f"Untensioned plate, R0 = {OPERATION.tension / 1e3:g} kN: c_cr (eta = 0) = {critical:.2f} m/s",
                 fontsize="medium")
    fig.tight_layout()
    plots.save(fig, out / "fig3_9_speed.png")

    rows = [(sweeps[0.0], "speed", 1.0, "speed c [m/s] (eta = 0)"),
            (tension_ds, "tension", 1e-3, f"strain R0 [kN] ({SPEED:g} m/s, eta = 1)"),
            (tensioning_ds, "stress.tensioning", 1e-3, f"roll tensioning [kN/m] ({SPEED:g} m/s, eta = 1)")]
    fig, axes = plt.subplots(len(rows), 2, figsize=(11, 3.2 * len(rows)))
    for (ds, name, scale, label), (locus, curve) in zip(rows, axes):
        p = ds[name].values * scale
        for k in range(ds.sizes["mode"]):
            sigma, omega = ds["growth_rate"].values[:, k], ds["frequency"].values[:, k]
            locus.plot(sigma, omega, ".", color=f"C{k}", ms=3.0)
            locus.plot(sigma[:1], omega[:1], "o", color=f"C{k}", mfc="none")
            curve.plot(p, ds["frequency_hz"].values[:, k], color=f"C{k}", lw=1.3, label=f"mode {k + 1}")
        locus.set_xlabel("Re(lambda) [1/s]")
        locus.set_ylabel("Im(lambda) [rad/s]")
        locus.set_title(f"root loci against {name} (circles: start)", fontsize="small")
        curve.set_xlabel(label)
        curve.set_ylabel("frequency [Hz]")
        for ax in (locus, curve):
            ax.grid(True, alpha=0.3)
    axes[0, 1].legend(fontsize="x-small", ncol=3)
    fig.tight_layout()
    plots.save(fig, out / "fig3_9_root_loci.png")


if __name__ == "__main__":
    sb.limit_blas_threads()  # one BLAS thread (SAWBLADE_BLAS_THREADS), as the sawblade command
    import pprint

    pprint.pprint(main("figures"))
